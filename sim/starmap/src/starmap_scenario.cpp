// Reading a star-map scenario (starmap.h): the shared sections, then [sky],
// [attitude], [motion], [starmap].
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "starsim/core/error.h"
#include "starsim/scene/param_table.h"
#include "starsim/starmap/starmap.h"

namespace starsim::starmap {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

void load_sky(const scene::ParamTable& t, const std::string& base_dir, const scene::Scenario& base, SkySpec& s) {
  const std::string c = t.get_choice("catalogue", "bsc", {"bsc", "csv", "synthetic"});
  s.source = c == "bsc" ? SkySpec::Source::Bsc : c == "csv" ? SkySpec::Source::Csv : SkySpec::Source::Synthetic;
  if (const auto f = t.opt_string("file")) {
    if (s.source == SkySpec::Source::Synthetic) t.fail("file", "a synthetic sky reads no file");
    if (f->empty()) t.fail("file", "must not be empty");
    const std::filesystem::path p(*f);
    s.file = p.is_absolute() ? p.string() : (std::filesystem::path(base_dir) / p).string();
  } else if (s.source == SkySpec::Source::Csv) {
    t.fail("catalogue", "catalogue = \"csv\" needs sky.file, a CSV with columns ra_deg, dec_deg, vmag");
  } else if (s.source == SkySpec::Source::Bsc) {
    s.file = sky::kXplanetBsc;
  }
  if (!s.file.empty()) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(s.file, ec)) {
      if (t.has("file")) t.fail("file", "'" + s.file + "' is not a readable file");
      t.fail("catalogue", "the Yale Bright Star Catalogue '" + s.file +
                              "' is missing: install Debian's xplanet (scripts/dev.sh does) or give sky.file");
    }
  }
  s.mag_limit = t.get_double_in("mag_limit", s.mag_limit, -2.0, 30.0, "mag");
  if (t.has("synthetic_mag_min") && s.source != SkySpec::Source::Synthetic)
    t.fail("synthetic_mag_min", "only a synthetic sky (catalogue = \"synthetic\") draws magnitudes");
  s.synthetic_mag_min = t.get_double_in("synthetic_mag_min", s.synthetic_mag_min, -2.0, 30.0, "mag");
  if (s.source == SkySpec::Source::Synthetic && !(s.synthetic_mag_min < s.mag_limit))
    t.fail("synthetic_mag_min", "must be below sky.mag_limit");
  s.epoch = t.get_string("epoch", s.epoch);
  try {
    s.apparent.epoch_jd = sky::parse_iso_datetime(s.epoch);
  } catch (const std::invalid_argument& e) {
    t.fail("epoch", e.what());
  }
  const std::string ab = t.get_choice("aberration", "none", {"none", "earth", "velocity"});
  s.apparent.aberration = ab == "none"    ? sky::ApparentParams::Aberration::None
                          : ab == "earth" ? sky::ApparentParams::Aberration::Earth
                                          : sky::ApparentParams::Aberration::Velocity;
  if (const auto v = t.opt_doubles("observer_velocity_km_s", 3)) {
    if (ab != "velocity") t.fail("observer_velocity_km_s", "is used only with sky.aberration = \"velocity\"");
    const double n = std::sqrt((*v)[0] * (*v)[0] + (*v)[1] * (*v)[1] + (*v)[2] * (*v)[2]);
    if (!(n <= 1000.0)) t.fail("observer_velocity_km_s", "the speed must be at most 1000 km/s");
    s.apparent.observer_velocity_km_s = {(*v)[0], (*v)[1], (*v)[2]};
  } else if (ab == "velocity") {
    t.fail("aberration", "aberration = \"velocity\" needs sky.observer_velocity_km_s = [vx, vy, vz] (ICRS axes)");
  }
  s.colour_temperature = t.get_bool("colour_temperature", false);
  if (s.colour_temperature && base.psf.model != scene::PsfModel::Polychromatic)
    t.fail("colour_temperature", "sets the temperature of a polychromatic PSF: needs psf.model = \"polychromatic\"");
}

void load_attitude(const scene::ParamTable& t, AttitudeSpec& a) {
  a.random = t.get_bool("random", false);
  const bool q = t.has("quaternion");
  const bool p = t.has("ra_deg") || t.has("dec_deg") || t.has("roll_deg");
  if (q && p) t.fail("quaternion", "give either quaternion or ra_deg/dec_deg/roll_deg, not both");
  if (q) {
    const auto v = t.opt_doubles("quaternion", 4);
    try {
      a.attitude = sky::Attitude::from_quaternion({(*v)[0], (*v)[1], (*v)[2], (*v)[3]});
    } catch (const ParamError& e) {
      t.fail("quaternion", e.reason());
    }
    return;
  }
  if (!p && !a.random)
    t.fail("ra_deg", "the attitude needs ra_deg and dec_deg (and roll_deg), a quaternion, or random = true");
  sky::Pointing pt;
  pt.ra_deg = t.get_double_in("ra_deg", 0.0, 0.0, 360.0, "deg");
  if (pt.ra_deg == 360.0) t.fail("ra_deg", "must be in [0, 360) deg, got 360");
  pt.dec_deg = t.get_double_in("dec_deg", 0.0, -90.0, 90.0, "deg");
  pt.roll_deg = t.get_double_in("roll_deg", 0.0, -180.0, 180.0, "deg");
  if (p && !(t.has("ra_deg") && t.has("dec_deg"))) t.fail(t.has("ra_deg") ? "dec_deg" : "ra_deg", "ra_deg and dec_deg go together");
  a.attitude = sky::Attitude::from_pointing(pt);
}

void load_motion(const scene::ParamTable& t, const scene::Scenario& base, MotionSpec& m) {
  if (const auto w = t.opt_doubles("rate_deg_s", 3)) {
    for (double x : *w)
      if (!(std::fabs(x) <= 50.0)) t.fail("rate_deg_s", "each rate must be in [-50, 50] deg/s");
    const double n = std::sqrt((*w)[0] * (*w)[0] + (*w)[1] * (*w)[1] + (*w)[2] * (*w)[2]);
    if (n * base.exposure_s > 30.0)
      t.fail("rate_deg_s", "turns the camera by more than 30 deg during the exposure: stars would cross the field");
    m.rate_rad_s = {(*w)[0] * kDeg, (*w)[1] * kDeg, (*w)[2] * kDeg};
  }
  m.frame_interval_s = t.get_double_in("frame_interval_s", base.exposure_s, 0.0, 1e8, "s");
  if (m.frame_interval_s < base.exposure_s)
    t.fail("frame_interval_s", "must be at least scene.exposure_s (frames do not overlap)");
}

void load_output(const scene::ParamTable& t, StarmapOutputSpec& o) {
  o.quicklook = t.get_bool("quicklook", o.quicklook);
  o.regions = t.get_bool("regions", o.regions);
  o.look.black_sigma = t.get_double_in("black_sigma", o.look.black_sigma, 0.0, 100.0);
  o.look.softening_sigma = t.get_double_in("softening_sigma", o.look.softening_sigma, 0.01, 1000.0);
  o.look.marker_radius_px = t.get_double_in("marker_radius_px", o.look.marker_radius_px, 1.0, 200.0, "px");
  o.mark_mag_limit = t.get_double_in("mark_mag_limit", o.mark_mag_limit, -2.0, 99.0, "mag");
}

}  // namespace

StarmapScenario parse_starmap_scenario(const std::string& text, const std::string& file_name,
                                       const std::string& base_dir, const std::vector<scene::Override>& overrides) {
  const scene::Document doc = scene::make_document(text, file_name, overrides, base_dir);
  const scene::ParamTable root(doc, file_name);
  root.set_driver("starsim starmap", scene::all_sections());
  scene::Scenario base = scene::parse_scenario_tables(root, doc.text, file_name, base_dir);
  base.frames = int(root.sub("scene").get_int_in("frames", base.frames, 1, 1000000));
  scene::load_output_settings(root.sub("output"), base.output);
  StarmapScenario s = parse_starmap_sections(root, base_dir, std::move(base));
  root.check_unused();
  return s;
}

StarmapScenario parse_starmap_sections(const scene::ParamTable& root, const std::string& base_dir,
                                       scene::Scenario base, bool random_attitudes) {
  StarmapScenario s;
  s.base = std::move(base);
  load_sky(root.sub("sky"), base_dir, s.base, s.sky);
  if (random_attitudes) s.attitude.random = true;
  else load_attitude(root.sub("attitude"), s.attitude);
  load_motion(root.sub("motion"), s.base, s.motion);
  load_output(root.sub("starmap"), s.output);
  return s;
}

StarmapScenario load_starmap_scenario(const std::string& path, const std::vector<scene::Override>& overrides) {
  const std::filesystem::path p(path);
  return parse_starmap_scenario(scene::read_scenario_text(path), path,
                                p.has_parent_path() ? p.parent_path().string() : ".", overrides);
}

}  // namespace starsim::starmap
