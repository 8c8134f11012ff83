// libFuzzer target: the scenario loader, starsim::scene::parse_scenario.
//
// Input: the text of a scenario TOML file. Expected failures are
// starsim::InputError ("file:line: key 'k': reason"); any other exception,
// crash, sanitizer report or hang is a finding.
//
// A scenario the loader accepts must be usable: when every PSF of it has a
// closed form or a cheap quadrature (gaussian, field-dependent gaussian,
// airy with order x subdivisions <= 16), the target also resolves it into a
// render::Scene (builds each star's PSF and its window radius) and adds the
// stars into a small expected-electrons window. Exceptions there are findings
// too (the loader accepted parameters the models reject). Set
// STARSIM_FUZZ_PARSE_ONLY=1 to fuzz the parser alone.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "fuzz_common.h"
#include "starsim/core/error.h"
#include "starsim/render/scene.h"
#include "starsim/scene/scenario.h"

namespace {

bool cheap(const starsim::scene::PsfSpec& p) {
  using starsim::scene::PsfModel;
  if (p.model == PsfModel::Gaussian) return true;
  if (p.model == PsfModel::Airy) return p.quadrature.order * p.quadrature.subdivisions <= 16;
  return false;
}

void use(const starsim::scene::Scenario& s) {
  if (s.stars.size() > 64 || !cheap(s.psf)) return;
  for (const auto& st : s.stars)
    if (st.psf && !cheap(*st.psf)) return;
  const starsim::render::Scene scene(s);
  const starsim::Window w{0, 0, std::min(s.detector.sensor.width_px, 16), std::min(s.detector.sensor.height_px, 16)};
  (void)scene.expected_electrons(w);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool parse_only = [] {
    const char* e = std::getenv("STARSIM_FUZZ_PARSE_ONLY");
    return e && *e && *e != '0';
  }();
  const std::string text(reinterpret_cast<const char*>(data), size);
  starsim::scene::Scenario s;
  try {
    s = starsim::scene::parse_scenario(text, "fuzz.toml", starsim_fuzz::empty_base_dir());
  } catch (const starsim::InputError& e) {
    starsim_fuzz::note(e.what());
    return 0;
  }
  starsim_fuzz::note("accepted");
  if (!parse_only) use(s);
  return 0;
}
