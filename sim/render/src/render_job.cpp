#include "starsim/render/render_job.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "starsim/core/error.h"
#include "starsim/io/exr.h"
#include "starsim/io/fits.h"
#include "starsim/io/output_dir.h"
#include "starsim/io/png.h"
#include "starsim/io/truth.h"
#include "starsim/render/scene.h"

namespace starsim::render {

namespace {

std::string frame_name(int f, const char* ext) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "frame_%04d.%s", f, ext);
  return buf;
}

}  // namespace

std::string run_render(const scene::Scenario& scenario, const RenderOptions& opt) {
  if (opt.out_dir.empty()) throw InputError("--out: an output folder is required");
  std::vector<std::string> formats = opt.formats.empty() ? scenario.output.formats : opt.formats;
  if (formats.empty()) throw InputError("--format: give at least one of exr, png, fits");
  for (std::size_t i = 0; i < formats.size(); ++i) {
    const auto& f = formats[i];
    if (f != "exr" && f != "png" && f != "fits")
      throw InputError("--format: '" + f + "' is not one of exr, png, fits");
    if (std::find(formats.begin(), formats.begin() + std::ptrdiff_t(i), f) != formats.begin() + std::ptrdiff_t(i))
      throw InputError("--format: '" + f + "' is listed twice");
  }
  const int frames = opt.frames.value_or(scenario.frames);
  const std::uint64_t seed = opt.seed.value_or(scenario.seed);

  const Scene scene(scenario);  // validates and builds everything before any file is written
  io::OutputDir out(opt.out_dir, {opt.force, "render"});  // locked and checked before the work
  for (const auto& w : scene.warnings()) opt.monitor.warning(w);
  const auto& det = scene.detector().params();

  io::FrameMeta meta;
  meta.exposure_s = scenario.exposure_s;
  meta.gain_e_per_dn = det.adc.gain_e_per_dn;
  meta.read_noise_e = det.noise.read_noise_e;
  meta.saturate_dn = scene.detector().saturation_dn();
  meta.adc_bits = det.adc.adc_bits;
  meta.bunit = "adu";
  meta.seed = seed;
  meta.scenario = scenario.text;

  const Window full = scene.frame();
  const ImageD expected = scene.expected_electrons(full);
  const auto patterns = scene.detector().fixed_pattern(seed, full);
  std::vector<io::Channel> channels;
  if (scenario.output.electrons_channel)
    channels.push_back({"electrons",
                        convert<float>(scene.detector().mean_electrons(expected, scenario.exposure_s, seed, &patterns)),
                        "electron"});

  std::vector<io::TruthRow> truth;
  opt.monitor.progress("frames", 0, std::uint64_t(frames));
  const auto t0 = std::chrono::steady_clock::now();
  for (int f = 0; f < frames; ++f) {
    const ImageF dn = scene.detector().expose(expected, scenario.exposure_s, seed, std::uint32_t(f), &patterns);
    meta.frame = f;
    for (const auto& fmt : formats) {
      if (fmt == "exr") io::write_exr(out.path(frame_name(f, "exr")), dn, meta, channels);
      if (fmt == "png") io::write_png(out.path(frame_name(f, "png")), dn, meta);
      if (fmt == "fits") io::write_fits(out.path(frame_name(f, "fits")), dn, meta);
    }
    for (const auto& st : scene.stars())
      truth.push_back({f, st.id, st.x_px, st.y_px, st.electrons,
                       st.magnitude ? *st.magnitude : std::numeric_limits<double>::quiet_NaN(),
                       st.field_x_deg, st.field_y_deg, st.in_frame, st.flux_in_frame_e});
    opt.monitor.progress("frames", std::uint64_t(f) + 1, std::uint64_t(frames));
  }
  io::write_truth_csv(out.path("truth.csv"), truth);
  io::write_truth_json(out.path("truth.json"), truth);
  io::write_text_atomic(out.path("scenario.toml"), scenario.text);
  out.commit();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::ostringstream note;
  note << "rendered and wrote " << frames << " frame(s) in " << std::setprecision(3) << secs << " s ("
       << (secs > 0 ? frames / secs : 0.0) << " frames/s)";
  opt.monitor.note(note.str());

  std::ostringstream os;
  os << "starsim render: " << frames << " frame(s) of " << full.width << " x " << full.height << " px, "
     << scene.stars().size() << " star(s), seed " << seed << ", formats";
  for (const auto& f : formats) os << " " << f;
  os << " -> " << opt.out_dir << "\n";
  return os.str();
}

}  // namespace starsim::render
