// The commands on given data (a camera's or starsim's): extract, compensate;
// and sensors, the built-in sensors (command.h).
#include <iostream>
#include <memory>

#include "command.h"
#include "starsim/experiments/compensate.h"
#include "starsim/experiments/extract_run.h"
#include "starsim/scene/sensor.h"

namespace starsim::cli {

namespace {

// extract's detection and measurement options, each overriding its
// ExtractParams field only when given.
struct ExtractArgs {
  experiments::ExtractOptions xo;
  std::optional<double> k, thr, fwhm, gain, sat, mincont;
  std::optional<int> box, fbox, minarea, maxarea, nthresh, margin;

  void declare(CLI::App& a) {
    a.add_option("frames", xo.frames, "frame files: .fits .fit .fts .fz .png .exr .tif .tiff")->required();
    a.add_option("--centroider", xo.centroider_text,
                 "threshold_cog, cog, squared_cog, windowed_cog, gauss_fit (default), or a JSON file of the "
                 "centroider form (see starsim microstep's models)");
    a.add_option("--model", xo.model_json,
                 "compensation model or correction set JSON (starsim microstep's models/): adds x_corrected, "
                 "y_corrected");
    a.add_option("--k-sigma", k, "detection threshold in background rms (default 3)");
    a.add_option("--threshold-dn", thr, "fixed detection threshold in DN above the local background instead");
    a.add_option("--filter-fwhm", fwhm, "Gaussian detection filter FWHM in px, 0 = none (default 2)");
    a.add_option("--box", box, "background mesh box in px (default 64)");
    a.add_option("--filter-boxes", fbox, "median filter over the mesh in boxes, odd (default 3)");
    a.add_option("--min-area", minarea, "smallest source in px (default 5)");
    a.add_option("--max-area", maxarea, "largest blob in px, 0 = no limit (default 0)");
    a.add_option("--deblend-nthresh", nthresh, "deblending levels, 1 = no deblending (default 32)");
    a.add_option("--deblend-mincont", mincont, "deblending contrast (default 0.005)");
    a.add_option("--roi-margin", margin, "centroid ROI: the source's box grown by this many px (default 2)");
    a.add_option("--gain", gain, "conversion gain in e-/DN (default: the frame's GAIN)");
    a.add_option("--saturation", sat, "saturation level in DN (default: the frame's SATURATE)");
  }

  int run(Common& c) {
    auto& xp = xo.params;
    xp.centroider = experiments::parse_centroider_option(xo.centroider_text.empty() ? "gauss_fit" : xo.centroider_text);
    if (k && thr) throw InputError("extract: give --k-sigma or --threshold-dn, not both");
    if (k) xp.k_sigma = *k;
    if (thr) {
      xp.threshold_mode = analysis::ThresholdMode::Fixed;
      xp.threshold_dn = *thr;
    }
    if (fwhm) xp.filter_fwhm_px = *fwhm;
    if (box) xp.background.box_px = *box;
    if (fbox) xp.background.filter_boxes = *fbox;
    if (minarea) xp.min_area_px = *minarea;
    if (maxarea) xp.max_area_px = *maxarea;
    if (nthresh) xp.deblend.nthresh = *nthresh;
    if (mincont) xp.deblend.min_cont = *mincont;
    if (margin) xp.roi_margin_px = *margin;
    if (gain) xp.gain_e_per_dn = *gain, xo.gain_given = true;
    if (sat) xp.saturation_dn = *sat, xo.saturation_given = true;
    xo.out_dir = c.out;
    xo.force = c.force;
    xo.monitor = c.console->monitor("extract");
    const std::string summary = experiments::run_extract(xo);
    c.console->finish();
    c.console->out(summary);
    return 0;
  }
};

const Registrar extract{
    {.name = "extract",
     .help = "extract sources from frames (starsim's or a camera's): background mesh, deblending, centroids with "
             "uncertainties, compensation",
     .order = 110,
     .takes = Command::kOut | Command::kForce,
     .declare = [](CLI::App& a) {
       auto x = std::make_shared<ExtractArgs>();
       x->declare(a);
       return [x](Common& c) { return x->run(c); };
     }}};

struct CompensateArgs {
  std::string model, centroids;
};

const Registrar compensate{
    {.name = "compensate",
     .help = "apply a fitted compensation model to a centroid table",
     .order = 100,
     .takes = Command::kOut,
     .out_help = "output CSV (default: standard output)",
     .declare = [](CLI::App& a) {
       auto p = std::make_shared<CompensateArgs>();
       a.add_option("model", p->model, "model JSON written by `starsim microstep`")->required();
       a.add_option("centroids", p->centroids, "CSV with x and y columns (0-based pixels)")->required();
       return [p](Common& c) {
         const std::string text = experiments::run_compensate(p->model, p->centroids, c.out);
         if (c.out.empty()) std::cout << text;  // the table itself: printed even with -q
         else c.console->out(text);
         return 0;
       };
     }}};

const Registrar sensors{
    {.name = "sensors",
     .help = "list the built-in sensors a scenario names with sensor = \"builtin:NAME\", or print one's TOML",
     .order = 120,
     .takes = 0,
     .declare = [](CLI::App& a) {
       auto name = std::make_shared<std::string>();
       a.add_option("sensor", *name, "a built-in sensor (builtin:NAME): print its TOML");
       return [name](Common&) {
         if (name->empty()) {
           for (const auto& b : scene::builtin_sensors())
             std::cout << "builtin:" << b.name << "  " << b.description << "\n";
           return 0;
         }
         if (const scene::BuiltinSensor* b = scene::find_builtin_sensor(*name)) {
           std::cout << b->text;
           return 0;
         }
         throw InputError("sensors: '" + *name + "' is not a built-in sensor (there is " +
                          scene::builtin_sensor_names() + ")");
       };
     }}};

}  // namespace

}  // namespace starsim::cli
