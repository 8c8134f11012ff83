#pragma once
// Scenario: everything a run needs, as plain structs in SI / pixel units,
// built once from a TOML file (units in the key names, e.g. pixel_pitch_um,
// converted here) and validated with file/line messages. Nothing below sim
// knows about TOML. The key reference is README.md, section "Scenario format".
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "starsim/core/image.h"
#include "starsim/detector/detector.h"
#include "starsim/optics/airy.h"
#include "starsim/optics/camera.h"
#include "starsim/optics/defocus.h"
#include "starsim/optics/field.h"
#include "starsim/optics/gaussian.h"
#include "starsim/optics/photometry.h"
#include "starsim/optics/polychromatic.h"
#include "starsim/optics/psf.h"
#include "starsim/optics/tabulated.h"
#include "starsim/scene/overrides.h"
#include "starsim/scene/sensor.h"

namespace starsim::scene {

enum class PsfModel { Gaussian, Airy, Defocus, Polychromatic, Tabulated };

// One PSF description ([psf] or a star's [star.psf]).
struct PsfSpec {
  PsfModel model = PsfModel::Gaussian;
  optics::GaussianParams gaussian;        // gaussian, and the core of defocus = gaussian
  optics::AiryParams airy;                // airy, defocus with airy core, polychromatic
  bool defocus_airy_core = false;         // defocus: core = "airy"
  optics::DefocusParams defocus;          // defocus, and optional blur of polychromatic
  optics::PolychromaticParams polychromatic;
  std::shared_ptr<const ImageD> table;    // tabulated: the loaded samples
  optics::TabulatedParams tabulated;
  std::string table_file;                 // tabulated: where the samples came from
  bool field_dependent = false;           // [psf.field] given (any model: optics/field_stretch.h)
  optics::FieldPsfParams field;
  optics::QuadratureParams quadrature;    // accuracy knob (numeric models)
  int table_samples_per_scale = 0;        // accuracy knob; 0 = the model's default
};

struct StarSpec {
  std::int64_t id = 0;  // 0 .. 2^53 (exact in JSON), unique in a scenario
  std::string where;    // "FILE:LINE" of its [[star]] table, for messages
  // Position: pixel coordinates, or field angles projected through the camera.
  std::optional<double> x_px, y_px, field_x_deg, field_y_deg;
  // Brightness: visual magnitude through the photometry, or electrons directly
  // (photo-electrons per exposure on a 100% fill-factor pixel).
  std::optional<double> magnitude, electrons;
  std::optional<PsfSpec> psf;  // overrides the scenario's [psf]
};

struct RenderSettings {
  double flux_eps = 1e-9;        // window: flux outside the star window at most this (PSF radius hint)
  int max_radius_px = 64;        // window: half-size cap, px
  double smear_step_px = 0.5;    // motion smear: track length per 3-point Gauss-Legendre segment, px
};

struct OutputSettings {
  std::vector<std::string> formats{"exr", "png", "fits"};
  bool electrons_channel = true;  // EXR: add the noise-free expected electrons channel
};

struct Scenario {
  std::string file = "<default>";  // for messages
  std::string text;                // the TOML text (stored in outputs)
  SensorInfo sensor;               // the `sensor` it names, and what it changes (sensor.h)
  std::string frame_where;         // "FILE:LINE: key 'camera.width_px'", for the frame-size checks
  double exposure_s = 0.1;
  int frames = 1;
  std::uint64_t seed = 1;
  optics::CameraParams camera;
  optics::PhotometryParams photometry;
  PsfSpec psf;
  detector::DetectorParams detector;
  RenderSettings render;
  OutputSettings output;
  std::vector<StarSpec> stars;

  // The camera model on this scenario's frame: the frame size lives in one
  // place, detector.sensor ([camera] width_px / height_px in the file).
  optics::Camera camera_model() const { return optics::Camera(camera, detector.sensor.size()); }
};

// Every section any starsim command reads (for "section not read by" messages).
const std::vector<std::string>& all_sections();

// Bounds on physical quantities beyond which the input is refused as absurd
// (README "Input limits"): electrons or electron rates per pixel or star, and
// star positions in pixels.
inline constexpr double kMaxElectrons = 1e15;
inline constexpr double kMaxPositionPx = 1e7;
inline constexpr double kMaxPsfWidthPx = 1000.0;

// Parses and validates a scenario for `starsim render`: the shared sections
// below plus [output] and [[star]], and checks that a frame fits in memory.
// InputError "FILE:LINE: key 'k': reason".
// `overrides` (--set, overrides.h) are applied to the document first; then
// Scenario::text is the effective document as TOML.
Scenario load_scenario(const std::string& path, const std::vector<Override>& overrides = {});
Scenario parse_scenario(const std::string& text, const std::string& file_name, const std::string& base_dir = ".",
                        const std::vector<Override>& overrides = {});
// The sections every experiment shares ([scene] exposure_s and seed,
// [camera], [photometry], [psf], [detector], [render]), without the final
// root.check_unused(), for drivers that read further sections ([microstep],
// ...) from the same document and then call root.check_unused() themselves.
class ParamTable;
Scenario parse_scenario_tables(const ParamTable& root, const std::string& text, const std::string& file_name,
                               const std::string& base_dir = ".");
// [output] formats and electrons_channel into `out`.
void load_output_settings(const ParamTable& output, OutputSettings& out);
// Refuses (InputError at camera.width_px) a frame that does not fit in memory
// for a render driver (full-frame expected electrons, patterns, DN, writer).
// The drivers call it once they know their formats, after loading the image
// plugin if they need it, so that the check counts the plugin's libraries.
void check_frame_memory(const Scenario& s);
// The text of a scenario file (a regular file of at most kMaxScenarioBytes).
std::string read_scenario_text(const std::string& path);

// A scenario document ready for a loader: parsed, its sensor merged in
// (sensor.h), the overrides applied, and the text to record (the file's
// text, or the effective document when it names a sensor or overrides were
// given, so that a run folder's scenario reproduces the run by itself).
struct Document {
  toml::table root;
  std::map<const toml::node*, std::string> origins;
  std::set<const toml::node*> sensor_sections;  // sections wholly from the sensor: a command may leave them unread
  std::string text;
};
Document make_document(const std::string& text, const std::string& file_name, const std::vector<Override>& overrides,
                       const std::string& base_dir = ".");

// The embedded default scenario (scenarios/default.toml, compiled in).
Scenario default_scenario(const std::vector<Override>& overrides = {});
const std::string& default_scenario_text();

// Builds the PSF of a star at field angles (fx, fy) deg.
optics::PsfPtr build_psf(const PsfSpec& spec, double field_x_deg, double field_y_deg);

}  // namespace starsim::scene
