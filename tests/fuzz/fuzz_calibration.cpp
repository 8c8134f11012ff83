// libFuzzer target: the calibration loader, starsim::calibrate::parse_calibration
// (its parameters, targets, optimiser, and the base scenario loaded at the
// start and at every bound).
//
// Expected failures are starsim::InputError; anything else is a finding. An
// accepted calibration has parameters, each with min < max and its start
// within them.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.h"
#include "starsim/calibrate/calibrate.h"
#include "starsim/core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  starsim::calibrate::CalibrationSpec s;
  try {
    s = starsim::calibrate::parse_calibration(text, "fuzz.toml", starsim_fuzz::empty_base_dir());
  } catch (const starsim::InputError& e) {
    starsim_fuzz::note(e.what());
    return 0;
  }
  starsim_fuzz::note("accepted");
  if (s.parameters.empty()) starsim_fuzz::property_failed("a calibration without parameters accepted", text);
  for (const auto& p : s.parameters)
    if (!(p.min < p.max && p.start >= p.min && p.start <= p.max))
      starsim_fuzz::property_failed("a parameter's start lies outside its bounds", p.key);
  return 0;
}
