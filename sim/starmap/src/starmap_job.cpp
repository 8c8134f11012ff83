// The `starsim starmap` driver (starmap.h): frames, WCS, truth, attitude,
// quick-looks and regions, written atomically into one folder.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <optional>
#include <sstream>

#include "starsim/core/error.h"
#include "starsim/core/parallel.h"
#include "starsim/io/exr.h"
#include "starsim/io/fits.h"
#include "starsim/io/frames.h"
#include "starsim/io/output_dir.h"
#include "starsim/io/png.h"
#include "starsim/io/table.h"
#include "starsim/render/render_job.h"
#include "starsim/starmap/starmap.h"

namespace starsim::starmap {

namespace {

std::string star_label(const StarTruth& t) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%lld V=%.2f", static_cast<long long>(t.id), t.vmag);
  return buf;
}

io::Table truth_table() {
  using io::ColumnType;
  return io::Table("starmap_truth", {{"frame", "", ColumnType::Integer},
                                     {"star_id", "", ColumnType::Integer},
                                     {"x_px", "px", ColumnType::Real},
                                     {"y_px", "px", ColumnType::Real},
                                     {"flux_e", "electron", ColumnType::Real},
                                     {"magnitude", "mag", ColumnType::Real},
                                     {"field_x_deg", "deg", ColumnType::Real},
                                     {"field_y_deg", "deg", ColumnType::Real},
                                     {"in_frame", "", ColumnType::Integer},
                                     {"flux_in_frame_e", "electron", ColumnType::Real},
                                     {"saturated", "", ColumnType::Integer},
                                     {"ra_deg", "deg", ColumnType::Real},
                                     {"dec_deg", "deg", ColumnType::Real},
                                     {"catalogue_ra_deg", "deg", ColumnType::Real},
                                     {"catalogue_dec_deg", "deg", ColumnType::Real},
                                     {"bv", "mag", ColumnType::Real},
                                     {"x_start_px", "px", ColumnType::Real},
                                     {"y_start_px", "px", ColumnType::Real},
                                     {"x_mid_px", "px", ColumnType::Real},
                                     {"y_mid_px", "px", ColumnType::Real},
                                     {"x_end_px", "px", ColumnType::Real},
                                     {"y_end_px", "px", ColumnType::Real}});
}

io::Table attitude_table() {
  using io::ColumnType;
  return io::Table("starmap_attitude", {{"frame", "", ColumnType::Integer},
                                        {"t_mid_s", "s", ColumnType::Real},
                                        {"date_obs", "UTC", ColumnType::Text},
                                        {"ra_deg", "deg", ColumnType::Real},
                                        {"dec_deg", "deg", ColumnType::Real},
                                        {"roll_deg", "deg", ColumnType::Real},
                                        {"qw", "", ColumnType::Real},
                                        {"qx", "", ColumnType::Real},
                                        {"qy", "", ColumnType::Real},
                                        {"qz", "", ColumnType::Real},
                                        {"stars", "", ColumnType::Integer},
                                        {"stars_in_frame", "", ColumnType::Integer},
                                        {"sip_order", "", ColumnType::Integer},
                                        {"sip_max_residual_px", "px", ColumnType::Real}});
}

// One frame's metadata: the run's, plus its attitude (ICRS -> camera,
// Hamilton, scalar first, in every format), time, WCS, the sensor the
// scenario names and the camera's plate.
io::FrameMeta frame_meta(const io::FrameMeta& run, int k, const StarmapFrame& f, const Wcs& wcs,
                         const StarmapScenario& s, const optics::Camera& cam, double bias_dn) {
  io::FrameMeta m = run;
  m.frame = k;
  const sky::Quaternion q = f.attitude.quaternion();
  const double qv[4] = {q.w, q.x, q.y, q.z};
  for (int i = 0; i < 4; ++i) {
    char v[40];
    std::snprintf(v, sizeof v, "%.17g", qv[i]);
    m.extras[std::string("attitude_q") + "wxyz"[i]] = v;
  }
  m.extras["date_obs"] = f.date_obs;
  m.keywords = wcs.keywords;
  m.keywords.push_back({"DATE-OBS", 0.0, f.date_obs, "UTC start of the exposure", false});
  m.keywords.push_back({"MJD-OBS", f.mjd_obs, "", "[d] MJD (UTC) start of the exposure", false});
  if (const std::string& sensor = s.base.sensor.name; !sensor.empty()) {  // scene/sensor.h
    const std::string shown = sensor.size() <= 68 ? sensor : std::filesystem::path(sensor).filename().string();
    m.keywords.push_back({"INSTRUME", 0.0, shown.substr(0, 68), "the starsim sensor (scenario key sensor)", false});
    m.extras["sensor"] = sensor;
  }
  if (s.base.camera.pixel_pitch_m) {
    const double pitch_um = *s.base.camera.pixel_pitch_m * 1e6;
    m.keywords.push_back({"FOCALLEN", cam.focal_length_px() * pitch_um * 1e-3, "", "[mm] focal length", false});
    m.keywords.push_back({"XPIXSZ", pitch_um, "", "[um] pixel size along x", false});
    m.keywords.push_back({"YPIXSZ", pitch_um, "", "[um] pixel size along y", false});
  }
  m.keywords.push_back({"BIAS", bias_dn, "", "[ADU] bias (offset) of every pixel", false});
  return m;
}

}  // namespace

std::string run_starmap(const StarmapScenario& s, const StarmapOptions& opt) {
  if (opt.out_dir.empty()) throw InputError("--out: an output folder is required");
  const std::vector<std::string>& formats = s.base.output.formats;  // checked by the loader
  const int frames = s.base.frames;
  const std::uint64_t seed = s.base.seed;

  // EXR goes through the image plugin: loaded before the memory check, which then counts its libraries.
  for (const auto& f : formats)
    if (io::frame_writer(f, "output.formats").image_plugin) io::preload_image_plugin();
  scene::check_frame_memory(s.base);
  const Starmap map(s);  // the catalogue is read (and refused) before any file is written
  io::OutputDir out(opt.out_dir, {opt.force, "starmap"});
  const render::Scene& base = map.scene();
  const detector::Detector& det = base.detector();
  const auto& dp = det.params();
  // PRNU / DSNU once for a sequence; one frame computes them on the fly, band by band.
  std::optional<detector::FixedPattern> fixed;
  if (frames > 1) fixed = det.fixed_pattern(seed, base.frame());
  const detector::FixedPattern* patterns = fixed ? &*fixed : nullptr;
  const optics::Camera& cam = base.camera();

  io::FrameMeta meta;
  meta.exposure_s = s.base.exposure_s;
  meta.gain_e_per_dn = dp.adc.gain_e_per_dn;
  meta.read_noise_e = dp.noise.read_noise_e;
  meta.saturate_dn = det.saturation_dn();
  meta.adc_bits = dp.adc.adc_bits;
  meta.seed = seed;
  meta.scenario = s.base.text;
  // The catalogue's file name (its path is in the scenario), short enough for one FITS card.
  {
    std::string c = std::filesystem::path(map.catalogue().source).filename().string();
    if (c.empty()) c = map.catalogue().source;
    if (c.size() > 40) c = "..." + c.substr(c.size() - 37);
    meta.extras["catalogue"] = c;
  }

  io::Table truth = truth_table(), attitude = attitude_table();
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t total_stars = 0, total_in = 0;
  opt.monitor.progress("frames", 0, std::uint64_t(frames));
  // Frames are built, rendered and written in parallel, each by one worker
  // (its render is banded in parallel too); the tables are assembled in frame
  // order afterwards, so the folder does not depend on the thread count.
  struct FrameRows {
    std::vector<std::vector<io::Cell>> truth;
    std::vector<io::Cell> attitude;
    std::size_t stars = 0, in = 0;
  };
  std::vector<FrameRows> rows(static_cast<std::size_t>(frames));
  std::atomic<std::uint64_t> done{0};
  starsim::parallel_for(0, frames, [&](int k) {
    ImageF dn(base.frame());
    StarmapFrame f = map.frame(k, seed);
    const render::Scene scene = base.with_stars(f.stars);
    scene.render_into(dn, std::uint32_t(k), seed, patterns);
    flag_saturated(f, dn, det.saturation_dn());
    const Wcs wcs = tan_sip_wcs(f.attitude, cam);
    if (wcs.sip_max_residual_px > 0.01)
      opt.monitor.warning(render::frame_file_name(k, "") + ": the SIP fit of the camera's distortion leaves up to " +
                          std::to_string(wcs.sip_max_residual_px) + " px (order 9)");

    const io::FrameMeta m = frame_meta(meta, k, f, wcs, s, cam, dp.adc.bias_dn);
    const sky::Quaternion q = f.attitude.quaternion();
    const sky::Pointing pt = f.attitude.pointing();

    std::vector<io::Channel> channels;
    for (const auto& fmt : formats) {
      const io::FrameWriter& w = io::frame_writer(fmt, "output.formats");
      if (w.extra_channels && s.base.output.electrons_channel && channels.empty())
        channels.push_back({"electrons",
                            convert<float>(det.mean_electrons(scene.expected_electrons(base.frame()),
                                                              s.base.exposure_s, seed, patterns)),
                            "electron"});
      io::write_frame(out.path(render::frame_file_name(k, std::string(w.extension).c_str())), dn, m,
                      w.extra_channels ? std::span<const io::Channel>(channels) : std::span<const io::Channel>());
    }
    std::vector<Mark> marks;
    std::size_t in = 0;
    for (const auto& t : f.truth) {
      in += t.in_frame;
      if (t.in_frame && t.vmag < s.output.mark_mag_limit) marks.push_back({t.x_px, t.y_px, star_label(t)});
    }
    if (s.output.quicklook) {
      io::FrameMeta qm;
      qm.adc_bits = 8;
      qm.bunit = "quick-look (asinh stretch)";
      qm.frame = k;
      qm.seed = seed;
      io::write_png(out.path(render::frame_file_name(k, "_quicklook.png")), quicklook(dn, marks, s.output.look), qm);
    }
    if (s.output.regions)
      io::write_text_atomic(out.path(render::frame_file_name(k, ".reg")), ds9_regions(marks, s.output.look.marker_radius_px));

    FrameRows& r = rows[static_cast<std::size_t>(k)];
    for (const auto& t : f.truth)
      r.truth.push_back({t.frame, t.id, t.x_px, t.y_px, t.flux_e, t.vmag, t.field_x_deg, t.field_y_deg,
                     std::int64_t(t.in_frame), t.flux_in_frame_e, std::int64_t(t.saturated), t.ra_deg, t.dec_deg,
                     t.catalogue_ra_deg, t.catalogue_dec_deg, t.bv, t.x_start_px, t.y_start_px, t.x_mid_px,
                     t.y_mid_px, t.x_end_px, t.y_end_px});
    r.attitude = {std::int64_t(k), f.t_mid_s, f.date_obs, pt.ra_deg, pt.dec_deg, pt.roll_deg, q.w, q.x, q.y, q.z,
                      std::int64_t(f.truth.size()), std::int64_t(in), std::int64_t(wcs.sip_order),
                      wcs.sip_max_residual_px};
    r.stars = f.truth.size();
    r.in = in;
    opt.monitor.progress("frames", ++done, std::uint64_t(frames));
  });
  for (auto& r : rows) {
    for (auto& row : r.truth) truth.add_row(std::move(row));
    attitude.add_row(std::move(r.attitude));
    total_stars += r.stars;
    total_in += r.in;
  }
  out.write_table("truth.csv", truth);
  io::write_text_atomic(out.path("truth.json"), truth.to_json().dump(1) + "\n");
  out.write_table("attitude.csv", attitude);
  io::write_text_atomic(out.path("attitude.json"), attitude.to_json().dump(1) + "\n");
  io::write_text_atomic(out.path("scenario.toml"), s.base.text);
  out.commit();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::ostringstream note;
  note << "rendered and wrote " << frames << " star map(s) in " << std::setprecision(3) << secs << " s";
  opt.monitor.note(note.str());

  std::ostringstream os;
  os << "starsim starmap: " << frames << " frame(s) of " << base.frame().width << " x " << base.frame().height
     << " px from " << map.catalogue().source << " (" << map.catalogue().stars.size() << " stars to V "
     << s.sky.mag_limit << "), " << total_in << " star(s) on the frames (" << total_stars
     << " with the margin), seed " << seed << " -> " << opt.out_dir << "\n";
  return os.str();
}

}  // namespace starsim::starmap
