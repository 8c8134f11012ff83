// libFuzzer target: the regression baseline reader, starsim::study::parse_baseline.
//
// Expected failures are starsim::InputError; anything else is a finding.
// Every accepted row must be consistent: a known metric, stderr >= 0 or NaN,
// n = 0 only beside a NaN mean.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.h"
#include "starsim/core/error.h"
#include "starsim/study/regress.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  starsim::study::Baseline b;
  try {
    b = starsim::study::parse_baseline(text, "fuzz.baseline.toml");
  } catch (const starsim::InputError& e) {
    starsim_fuzz::note(e.what());
    return 0;
  }
  starsim_fuzz::note("accepted");
  for (const auto& r : b.rows) {
    if (!(std::isnan(r.stderr_) || r.stderr_ >= 0)) starsim_fuzz::property_failed("a negative stderr accepted", r.metric);
    if (r.n == 0 && !std::isnan(r.mean)) starsim_fuzz::property_failed("n = 0 beside a mean accepted", r.metric);
  }
  return 0;
}
