#pragma once
// `starsim starmap`: star maps of the real sky. A catalogue (the Yale Bright
// Star Catalogue of Debian's xplanet, a CSV catalogue, or a synthetic sky) is
// seen at an attitude through the scenario's camera and detector, optionally
// with the camera turning during the exposure (motion smear), and written as
// frames (EXR/PNG/FITS; FITS with a TAN/SIP WCS), a truth table, an attitude
// table, a quick-look PNG and a ds9 region file per frame.
//
// Scenario sections besides the shared ones (README "Star maps"):
//   [sky]       catalogue = "bsc" | "csv" | "synthetic"; file; mag_limit; synthetic_mag_min;
//               epoch; aberration = "none" | "earth" | "velocity"; observer_velocity_km_s;
//               colour_temperature (B-V -> the polychromatic PSF's blackbody temperature)
//   [attitude]  ra_deg, dec_deg, roll_deg | quaternion = [w, x, y, z]; random
//   [motion]    rate_deg_s = [wx, wy, wz] (camera axes); frame_interval_s
//   [starmap]   quicklook, regions, black_sigma, softening_sigma, marker_radius_px,
//               mark_mag_limit
// Time: the attitude given is the one at the middle of frame 0's exposure
// (t = 0); frame k is exposed over [k dt - T/2, k dt + T/2], dt = frame_interval_s.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "starsim/core/monitor.h"
#include "starsim/render/scene.h"
#include "starsim/scene/scenario.h"
#include "starsim/sky/apparent.h"
#include "starsim/sky/attitude.h"
#include "starsim/sky/catalogue.h"
#include "starsim/starmap/quicklook.h"
#include "starsim/starmap/wcs.h"

namespace starsim::scene {
class ParamTable;
}

namespace starsim::starmap {

struct SkySpec {
  enum class Source { Bsc, Csv, Synthetic };
  Source source = Source::Bsc;
  std::string file;                 // bsc: sky::kXplanetBsc unless given; csv: required
  double mag_limit = 6.5;           // V: stars brighter than this are rendered
  double synthetic_mag_min = -1.5;  // synthetic: brightest V drawn
  std::string epoch = "2000-01-01T12:00:00";  // UTC of t = 0
  sky::ApparentParams apparent;     // epoch_jd from `epoch`; aberration
  bool colour_temperature = false;  // polychromatic PSF: T from the star's B-V
};

struct AttitudeSpec {
  sky::Attitude attitude;  // at t = 0 (frame 0's mid-exposure)
  bool random = false;     // every frame at a random attitude (uniform on SO(3), seeded)
};

struct MotionSpec {
  sky::Vec3 rate_rad_s{0, 0, 0};  // body rate, camera axes
  double frame_interval_s = 0;    // time between frame mid-exposures (>= exposure_s)
  bool moving() const { return rate_rad_s[0] != 0 || rate_rad_s[1] != 0 || rate_rad_s[2] != 0; }
};

struct StarmapOutputSpec {
  bool quicklook = true;  // frame_NNNN_quicklook.png
  bool regions = true;    // frame_NNNN.reg
  QuicklookParams look;
  double mark_mag_limit = 99;  // mark (and list in regions) stars brighter than this
};

struct StarmapScenario {
  scene::Scenario base;  // shared sections, [scene] frames, [output] formats
  SkySpec sky;
  AttitudeSpec attitude;
  MotionSpec motion;
  StarmapOutputSpec output;
};

StarmapScenario parse_starmap_scenario(const std::string& text, const std::string& file_name,
                                       const std::string& base_dir = ".",
                                       const std::vector<scene::Override>& overrides = {});
StarmapScenario load_starmap_scenario(const std::string& path, const std::vector<scene::Override>& overrides = {});
// The star-map sections ([sky], [attitude], [motion], [starmap]) of `root` on
// a base scenario already read from it, for drivers built on star maps
// (attitude/attitude_mc.h); the caller checks for unused keys.
// random_attitudes: [attitude] is not read and every frame is random.
StarmapScenario parse_starmap_sections(const scene::ParamTable& root, const std::string& base_dir,
                                       scene::Scenario base, bool random_attitudes = false);

// The embedded default (scenarios/starmap/orion.toml).
StarmapScenario default_starmap_scenario(const std::vector<scene::Override>& overrides = {});
const std::string& default_starmap_scenario_text();

// One star of one frame, as the truth table records it.
struct StarTruth {
  std::int64_t frame = 0;
  std::int64_t id = 0;
  double x_px = 0, y_px = 0;              // light centroid of the exposure (the track's, if moving)
  double flux_e = 0, flux_in_frame_e = 0;  // electrons per exposure (100% fill), and the rendered part
  double vmag = 0, bv = 0;                 // bv NaN when not known
  double field_x_deg = 0, field_y_deg = 0;  // at mid-exposure
  double ra_deg = 0, dec_deg = 0;          // apparent direction that was projected (ICRS)
  double catalogue_ra_deg = 0, catalogue_dec_deg = 0;
  bool in_frame = false;
  bool saturated = false;                  // a pixel within 1 px of its track reaches saturation
  double x_start_px = 0, y_start_px = 0, x_mid_px = 0, y_mid_px = 0, x_end_px = 0, y_end_px = 0;
};

// Everything about one frame before it is exposed.
struct StarmapFrame {
  int index = 0;
  double t_mid_s = 0;            // mid-exposure time from t = 0
  sky::Attitude attitude;        // at mid-exposure
  std::string date_obs;          // UTC of the exposure start
  double mjd_obs = 0;            // the same as MJD
  std::vector<render::StarInstance> stars;
  std::vector<StarTruth> truth;  // parallel to stars (saturated filled after exposure)
};

// The catalogue read once, then any frame built on demand (pure in (scenario, seed, frame)).
class Starmap {
 public:
  explicit Starmap(const StarmapScenario& s);
  StarmapFrame frame(int index, std::uint64_t seed) const;
  const sky::Catalogue& catalogue() const { return cat_; }
  const render::Scene& scene() const { return scene_; }  // parts and detector (no stars)
  // The random attitude of frame `index` for `seed` (uniform on SO(3): Shoemake 1992, Graphics Gems III).
  static sky::Attitude random_attitude(std::uint64_t seed, int index);

 private:
  const StarmapScenario& s_;
  sky::Catalogue cat_;
  render::Scene scene_;
};

// Marks the stars whose track reaches a saturated pixel of `dn`.
void flag_saturated(StarmapFrame& f, const ImageF& dn, double saturation_dn);

struct StarmapOptions {
  std::string out_dir;
  // Frames, seed and formats are the scenario's (scene.frames, scene.seed,
  // output.formats): --frames/--seed/--format are overrides of those keys.
  bool force = false;
  Monitor monitor;
};

// Renders and writes every frame; returns a short summary. InputError on bad
// input (nothing written), OutputError when a file cannot be written.
std::string run_starmap(const StarmapScenario& s, const StarmapOptions& opt);

}  // namespace starsim::starmap
