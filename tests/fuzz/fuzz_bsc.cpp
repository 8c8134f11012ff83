// libFuzzer target: the Bright Star Catalogue reader, starsim::sky::parse_bsc
// (xplanet's "Dec RA V "Name" HR HD SAO" lines, '#' comments).
//
// Expected failures are starsim::InputError; any other exception, crash,
// sanitizer report or hang is a finding. Every accepted star must satisfy the
// reader's own checks (RA in [0, 360), |Dec| <= 90, V in [-2, 30], ids unique).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <set>
#include <string>
#include <string_view>

#include "fuzz_common.h"
#include "starsim/core/error.h"
#include "starsim/sky/catalogue.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  starsim::sky::Catalogue c;
  try {
    c = starsim::sky::parse_bsc(text, "fuzz.bsc");
  } catch (const starsim::InputError& e) {
    starsim_fuzz::note(e.what());
    return 0;
  }
  starsim_fuzz::note("accepted");
  std::set<std::int64_t> ids;
  for (const auto& s : c.stars) {
    if (!(s.ra_deg >= 0 && s.ra_deg < 360 && std::abs(s.dec_deg) <= 90 && s.vmag >= -2 && s.vmag <= 30))
      starsim_fuzz::property_failed("an accepted star is out of range", std::to_string(s.ra_deg));
    if (!ids.insert(s.id).second) starsim_fuzz::property_failed("an accepted id is duplicated", std::to_string(s.id));
  }
  return 0;
}
