#include "starsim/render/render_job.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <atomic>
#include <sstream>

#include "starsim/core/error.h"
#include "starsim/core/experiment.h"
#include "starsim/io/exr.h"
#include "starsim/io/fits.h"
#include "starsim/io/frames.h"
#include "starsim/io/output_dir.h"
#include "starsim/io/png.h"
#include "starsim/io/truth.h"
#include "starsim/render/scene.h"

namespace starsim::render {

std::string frame_file_name(int f, const char* suffix) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "frame_%04d%s", f, suffix);
  return buf;
}

RenderExperiment::RenderExperiment(const Scene& scene, int frames, std::uint64_t seed)
    : scene_(scene), frames_(frames), seed_(seed) {
  if (frames > 1) patterns_ = scene.detector().fixed_pattern(seed, scene.frame());
}

std::vector<std::string> RenderExperiment::plan() const {
  std::vector<std::string> labels;
  for (int f = 0; f < frames_; ++f) {
    labels.push_back(frame_file_name(f, ""));
  }
  return labels;
}

// Rendered in bands (Scene::render_into): no full-frame expected-electrons
// image, the same bytes as exposing one.
ImageF RenderExperiment::run(std::size_t frame) const {
  ImageF out(scene_.frame());
  scene_.render_into(out, std::uint32_t(frame), seed_, patterns());
  return out;
}

std::vector<io::TruthRow> RenderExperiment::reduce(std::vector<ImageF> frames) const {
  std::vector<io::TruthRow> truth;
  for (std::size_t f = 0; f < frames.size(); ++f)
    for (const auto& st : scene_.stars())
      truth.push_back({int(f), st.id, st.x_px, st.y_px, st.electrons,
                       st.magnitude ? *st.magnitude : std::numeric_limits<double>::quiet_NaN(), st.field_x_deg,
                       st.field_y_deg, st.in_frame, st.flux_in_frame_e});
  return truth;
}

static_assert(Experiment<RenderExperiment>);

std::string run_render(const scene::Scenario& scenario, const RenderOptions& opt) {
  if (opt.out_dir.empty()) throw InputError("--out: an output folder is required");
  const std::vector<std::string>& formats = scenario.output.formats;  // checked by the loader
  const int frames = scenario.frames;
  const std::uint64_t seed = scenario.seed;

  // EXR goes through the image plugin: loaded before the memory check, which then counts its libraries.
  for (const auto& f : formats)
    if (io::frame_writer(f, "output.formats").image_plugin) io::preload_image_plugin();
  scene::check_frame_memory(scenario);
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
  const RenderExperiment e(scene, frames, seed);
  std::vector<io::Channel> channels;
  if (scenario.output.electrons_channel)
    channels.push_back({"electrons",
                        convert<float>(scene.detector().mean_electrons(scene.expected_electrons(full),
                                                                       scenario.exposure_s, seed, e.patterns())),
                        "electron"});

  opt.monitor.progress("frames", 0, std::uint64_t(frames));
  const auto t0 = std::chrono::steady_clock::now();
  // Frames are rendered in parallel and written as they finish, by the
  // worker that rendered them (the writers are reentrant: zlib, CFITSIO built
  // reentrant, one OpenImageIO output per file), then released.
  std::atomic<std::uint64_t> written{0};
  const CommitFn<RenderExperiment> commit = [&](std::size_t f, ImageF& dn) {
    io::FrameMeta m = meta;
    m.frame = int(f);
    for (const auto& fmt : formats) {
      const io::FrameWriter& w = io::frame_writer(fmt, "output.formats");
      io::write_frame(out.path(frame_file_name(int(f), std::string(w.extension).c_str())), dn, m,
                      w.extra_channels ? std::span<const io::Channel>(channels) : std::span<const io::Channel>());
    }
    dn = ImageF();
    opt.monitor.progress("frames", ++written, std::uint64_t(frames));
  };
  const std::vector<io::TruthRow> truth = run_experiment(e, commit);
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
