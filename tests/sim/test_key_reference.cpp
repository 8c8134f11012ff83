// The key reference in README.md and the loaders agree: every key a loader
// reads while loading every scenario, study and sensor shipped in
// scenarios/ (and variants reaching every PSF model and centroider) is
// documented in a README key table, and every documented key is accepted
// by its command (setting it is never "unknown key").
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "starsim/attitude/attitude_mc.h"
#include "starsim/calibrate/calibrate.h"
#include "starsim/core/error.h"
#include "starsim/experiments/microstep_scenario.h"
#include "starsim/io/fits.h"
#include "starsim/scene/param_table.h"
#include "starsim/scene/scenario.h"
#include "starsim/starmap/starmap.h"
#include "starsim/study/fieldgrid.h"
#include "starsim/study/regress.h"
#include "starsim/study/sweep.h"
#include "../scratch.h"

using namespace starsim;
namespace fs = std::filesystem;

namespace {

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool has_section(const std::string& text, const std::string& section) {
  return text.find("\n" + section) != std::string::npos || text.rfind(section, 0) == 0;
}

// Loads a shipped file with the loader of the command that takes it.
void load_shipped(const fs::path& p) {
  const std::string text = read(p), path = p.string();
  if (p.parent_path().filename() == "sensors") {
    scene::parse_scenario("sensor = \"" + path + "\"\n[[star]]\nx_px = 10.0\ny_px = 10.0\nelectrons = 1.0\n", "s.toml");
  } else if (has_section(text, "[baseline]")) {
    return;  // written by `regress --update`, not by hand
  } else if (has_section(text, "[sweep]") && !has_section(text, "[regress]")) {
    study::plan_sweep(study::load_sweep(path));
  } else if (has_section(text, "[regress]")) {
    study::load_regress(path);
  } else if (has_section(text, "[calibrate]")) {
    calibrate::load_calibration(path);
  } else if (has_section(text, "[montecarlo]")) {
    attitude::load_attitude_mc_scenario(path);
  } else if (has_section(text, "[fieldgrid]")) {
    study::load_fieldgrid_scenario(path);
  } else if (has_section(text, "[sky]")) {
    starmap::load_starmap_scenario(path);
  } else if (has_section(text, "[microstep]")) {
    experiments::load_microstep_scenario(path);
  } else {
    scene::load_scenario(path);
  }
}

const char* kStar = "\n[[star]]\nx_px = 30.0\ny_px = 30.0\nelectrons = 1000.0\n";
const char* kCamera = "[camera]\nwidth_px = 64\nheight_px = 64\nfov_x_deg = 2.0\npixel_pitch_um = 5.5\n";

// Render variants reaching the branches the shipped files do not take.
const std::vector<std::string>& render_variants() {
  static const std::vector<std::string> v{
      "[psf]\nmodel = \"airy\"\nwavelength_nm = 600.0\naperture_mm = 30.0\nobscuration = 0.2\n",
      "[psf]\nmodel = \"defocus\"\ncore = \"airy\"\nwavelength_nm = 600.0\naperture_mm = 30.0\ndefocus_um = 20.0\n",
      "[psf]\nmodel = \"defocus\"\ncore = \"gaussian\"\nsigma_px = 0.5\ndefocus_blur_px = 2.0\n",
      "[psf]\nmodel = \"polychromatic\"\naperture_mm = 30.0\ntemperature_K = 5800.0\nwavelength_min_nm = 400.0\n"
      "wavelength_max_nm = 900.0\nsamples = 8\nqe_curve = [[400.0, 0.3], [900.0, 0.5]]\n[psf.quadrature]\norder = 4\n"
      "subdivisions = 2\n",
      "[psf]\nmodel = \"gaussian\"\nfwhm_px = 1.2\n",
      "[psf]\nmodel = \"defocus\"\ncore = \"gaussian\"\nsigma_px = 0.5\ndefocus_blur_px = 2.0\n[psf.quadrature]\n"
      "table_samples_per_scale = 8\n",
      "[psf]\nmodel = \"gaussian\"\nsigma_x_px = 0.5\nsigma_y_px = 0.7\nangle_deg = 10.0\n",
      "[detector]\nhot_pixel_fraction = 0.001\nhot_pixel_rate_e_per_s = 100.0\ntemperature_K = 300.0\n"
      "reference_temperature_K = 293.0\ndoubling_K = 6.0\nshot_noise = true\nblooming = true\noffset_x_px = 0.1\n"
      "offset_y_px = 0.0\nfill_x = 0.8\nplacement = \"offset\"\n",
      "[camera]\nprincipal_x_px = 31.0\nprincipal_y_px = 33.0\nk2 = 0.01\n[photometry]\nzero_point_photons_per_s_m2 = 9e9\n"
      "band_factor = 0.9\n",
  };
  return v;
}

// A micro-step scenario's [centroid] for each method.
const std::vector<std::string>& centroid_variants() {
  static const std::vector<std::string> v{
      "method = \"cog\"\nthreshold = \"none\"\n",
      "method = \"windowed_cog\"\nsigma_px = 0.6\nroi_half_px = 4\n",
      "method = \"gauss_fit\"\nthreshold = \"none\"\nsigma_mode = \"elliptical\"\nbackground_dn = 8.0\n",
      "method = \"squared_cog\"\nthreshold = \"k_sigma\"\nk_sigma = 4.0\n",
  };
  return v;
}

// The README's key tables: "| key | ..." (or "| `[sec]` key | ..."), in the
// section a `[sec]` in the header cell or the nearest heading names.
std::set<std::string> documented_keys() {
  std::istringstream in(read(fs::path(STARSIM_SOURCE_DIR) / "README.md"));
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  const std::regex section_re(R"(`\[\[?([a-z_.]+)\]\]?`)");
  const std::regex rule_re(R"(^\|[-| :]+\|\s*$)");
  std::set<std::string> keys;
  std::string heading_section;
  for (std::size_t i = 0; i + 1 < lines.size(); ++i) {
    const std::string& l = lines[i];
    std::smatch m;
    if (l.rfind("#", 0) == 0) heading_section = std::regex_search(l, m, section_re) ? m[1].str() : "";
    if (l.rfind("|", 0) != 0 || !std::regex_match(lines[i + 1], rule_re)) continue;
    const std::string first = l.substr(1, l.find('|', 1) - 1);
    if (first.find("key") == std::string::npos) continue;
    std::string section = std::regex_search(first, m, section_re) ? m[1].str() : heading_section;
    if (first.find("top-level") != std::string::npos) section = "";
    for (std::size_t j = i + 2; j < lines.size() && lines[j].rfind("|", 0) == 0; ++j) {
      std::string cell = lines[j].substr(1, lines[j].find('|', 1) - 1);
      // A table-valued key lists its own keys in its meaning: "a table of `before`, ...".
      std::vector<std::string> children;
      if (const auto at = lines[j].find("a table of "); at != std::string::npos) {
        const std::string rest = lines[j].substr(at);
        const std::regex child_re("`([a-z_]+)`");
        for (auto it = std::sregex_iterator(rest.begin(), rest.end(), child_re); it != std::sregex_iterator(); ++it)
          children.push_back((*it)[1].str());
      }
      cell = std::regex_replace(cell, std::regex("[`\\[\\]]"), "");
      std::string prefix;  // "attitude.ra_deg, dec_deg": the later names share the first's table
      std::stringstream parts(std::regex_replace(cell, std::regex("[,/]"), " "));
      for (std::string k; parts >> k;) {
        if (const auto dot = k.rfind('.'); dot != std::string::npos) prefix = k.substr(0, dot + 1);
        else k = prefix + k;
        const bool qualified = !section.empty() && k.rfind(section + ".", 0) == 0;  // "[star.psf]" under [[star]]
        const std::string key = section.empty() || qualified ? k : section + "." + k;
        keys.insert(key);
        for (const auto& c : children) keys.insert(key + "." + c);
      }
    }
  }
  return keys;
}

}  // namespace

TEST_CASE("The README key tables and the loaders agree: every key read is documented, every documented key read", "[keys]") {
  scene::KeyCensus census;
  scene::set_key_census(&census);
  std::vector<std::string> loaded;
  for (const auto& e : fs::recursive_directory_iterator(fs::path(STARSIM_SOURCE_DIR) / "scenarios")) {
    if (e.path().extension() != ".toml") continue;
    INFO(e.path());
    CHECK_NOTHROW(load_shipped(e.path()));
  }
  for (const auto& v : render_variants()) {
    INFO(v);
    const std::string text = v.rfind("[camera]", 0) == 0 ? kCamera + v.substr(9) : kCamera + v;
    CHECK_NOTHROW(scene::parse_scenario(text + kStar, "variant.toml"));
  }
  {  // a tabulated PSF, from a FITS table next to its scenario
    static test::ScratchRoot root("keys");
    ImageF table(9, 9, 0.0f);
    table(4, 4) = 1.0f;
    io::write_fits(root.path() / "psf.fits", table, io::FrameMeta{});
    std::ofstream(root.path() / "t.toml")
        << kCamera << "[psf]\nmodel = \"tabulated\"\nfile = \"psf.fits\"\nsample_px = 0.5\n" << kStar;
    CHECK_NOTHROW(scene::load_scenario((root.path() / "t.toml").string()));
  }
  for (const auto& c : centroid_variants()) {
    INFO(c);
    const std::string& text = experiments::default_microstep_scenario_text();
    std::vector<scene::Override> ov{scene::parse_unset("centroid")};  // the sensor's, then this method's keys
    for (std::istringstream lines(c); true;) {
      std::string l;
      if (!std::getline(lines, l)) break;
      const auto eq = l.find(" = ");
      ov.push_back(scene::parse_override("centroid." + l.substr(0, eq) + "=" + l.substr(eq + 3)));
    }
    CHECK_NOTHROW(experiments::parse_microstep_scenario(text, "variant.toml", ".", ov));
  }
  scene::set_key_census(nullptr);

  const std::set<std::string> documented = documented_keys();
  const auto& sections = scene::all_sections();
  std::set<std::string> undocumented;
  for (const auto& k : census.values) {
    if (census.tables.count(k)) continue;  // a table, not a value
    if (std::find(sections.begin(), sections.end(), k) != sections.end()) continue;  // a section asked for
    // A star's [star.psf] takes the keys of [psf] (README: "[psf] (and per star [star.psf])").
    const std::string as_doc = k.rfind("star.psf.", 0) == 0 ? k.substr(5) : k;
    if (!documented.count(as_doc)) undocumented.insert(k);
  }
  std::string list;
  for (const auto& k : undocumented) list += " " + k;
  INFO("read but not documented:" << list);
  CHECK(undocumented.empty());
  CHECK(documented.size() > 150);

  std::set<std::string> never_read;
  for (const auto& k : documented)
    if (!census.values.count(k) && !census.tables.count(k) && !census.values.count("star." + k)) never_read.insert(k);
  std::string unread;
  for (const auto& k : never_read) unread += " " + k;
  INFO("documented but never read:" << unread);
  CHECK(never_read.empty());
}
