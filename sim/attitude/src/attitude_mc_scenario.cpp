// Reading an attitude Monte Carlo scenario (attitude_mc.h): the micro-step
// sections, the star-map sections, then [montecarlo].
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>

#include "starsim/analysis/compensation_methods.h"
#include "starsim/attitude/attitude_mc.h"
#include "starsim/core/error.h"
#include "starsim/scene/param_table.h"

namespace starsim::attitude {

namespace {
}

AttitudeMcScenario parse_attitude_mc_scenario(const std::string& text, const std::string& file_name,
                                              const std::string& base_dir, const std::vector<scene::Override>& overrides) {
  const scene::Document doc = scene::make_document(text, file_name, overrides, base_dir);
  const scene::ParamTable root(doc, file_name);
  root.set_driver("starsim attitude", scene::all_sections());
  if (root.has("attitude")) root.fail("attitude", "the Monte Carlo draws its attitudes (uniform on SO(3)): remove [attitude]");
  if (root.has("starmap")) root.fail("starmap", "not read by starsim attitude (it writes no frames): remove [starmap]");
  if (root.has("star")) root.fail("star", "the stars come from [sky]: remove [[star]]");
  AttitudeMcScenario s;
  s.text = doc.text;
  s.calibration = experiments::parse_microstep_tables(root, doc.text, file_name, base_dir, true);
  s.map = starmap::parse_starmap_sections(root, base_dir, s.calibration.base, true);
  s.map.output.quicklook = s.map.output.regions = false;

  const scene::ParamTable m = root.sub("montecarlo");
  MonteCarloParams& p = s.mc;
  p.attitudes = int(m.get_int_in("attitudes", p.attitudes, 1, 1000000));
  if (const auto v = m.opt_strings("models")) {
    for (const auto& name : *v)
      if (!analysis::find_compensation_method(name))
        m.fail("models", "'" + name + "' is not one of " + analysis::compensation_method_list());
    std::vector<std::string> seen;
    for (const auto& name : *v) {
      if (std::find(seen.begin(), seen.end(), name) != seen.end()) m.fail("models", "'" + name + "' is listed twice");
      seen.push_back(name);
    }
    p.models = *v;
  }
  for (const auto& name : p.models) {
    const auto& methods = s.calibration.compensation.methods;
    if (std::find(methods.begin(), methods.end(), name) == methods.end())
      root.sub("compensation").fail("methods", "montecarlo.models needs '" + name + "' among the fitted methods");
  }
  if (const auto v = m.opt_doubles("mag_limits")) {
    if (v->empty()) m.fail("mag_limits", "give at least one magnitude limit");
    for (double x : *v)
      if (!(x > -2 && x <= s.map.sky.mag_limit))
        m.fail("mag_limits", "each limit must be in (-2, sky.mag_limit = " + scene::message_number(s.map.sky.mag_limit) + "]");
    p.mag_limits = *v;
    std::sort(p.mag_limits.begin(), p.mag_limits.end());
  } else {
    p.mag_limits = {s.map.sky.mag_limit};
  }
  p.k_sigma = m.get_double_in("k_sigma", p.k_sigma, 1.0, 100.0);
  p.min_area_px = int(m.get_int_in("min_area_px", p.min_area_px, 1, 1000));
  p.tolerance_arcsec = m.get_double_in("tolerance_arcsec", p.tolerance_arcsec, 0.1, 3600.0, "arcsec");
  p.field_model = m.get_bool("field_model", p.field_model);
  p.field_degree = int(m.get_int_in("field_degree", p.field_degree, 0, 6));
  if (p.field_model) {
    // The joint fit needs at least as many distinct start field points per axis as the basis has terms.
    const int terms = (p.field_degree + 1) * (p.field_degree + 2) / 2;
    for (const double d : {0.0, 90.0}) {
      std::vector<std::array<double, 2>> points;
      for (const auto& r : s.calibration.runs) {
        if (std::fabs(r.direction_deg - d) > 1e-9) continue;
        const auto pt = experiments::run_start_deg(r);
        if (std::find(points.begin(), points.end(), pt) == points.end()) points.push_back(pt);
      }
      if (int(points.size()) < terms)
        m.fail("field_model", "a field model of degree " + std::to_string(p.field_degree) + " needs " +
                                  std::to_string(terms) + " micro-step runs at distinct field points along " +
                                  (d == 0.0 ? "x" : "y") + " (direction_deg " + (d == 0.0 ? "0" : "90") + "), found " +
                                  std::to_string(points.size()));
    }
  }
  root.check_unused();
  return s;
}

AttitudeMcScenario load_attitude_mc_scenario(const std::string& path, const std::vector<scene::Override>& overrides) {
  const std::filesystem::path fp(path);
  return parse_attitude_mc_scenario(scene::read_scenario_text(path), path,
                                    fp.has_parent_path() ? fp.parent_path().string() : ".", overrides);
}


}  // namespace starsim::attitude
