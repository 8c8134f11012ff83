// libFuzzer target: the star-map scenario loader, starsim::starmap::parse_starmap_scenario
// ([sky], [attitude], [motion], [starmap] over the render scenario).
//
// Expected failures are starsim::InputError; anything else is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.h"
#include "starsim/core/error.h"
#include "starsim/starmap/starmap.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto s = starsim::starmap::parse_starmap_scenario(text, "fuzz.toml", starsim_fuzz::empty_base_dir());
    if (s.base.frames < 1) starsim_fuzz::property_failed("a star map of no frame accepted", text);
  } catch (const starsim::InputError& e) {
    starsim_fuzz::note(e.what());
    return 0;
  }
  starsim_fuzz::note("accepted");
  return 0;
}
