// Micro-step runs: trajectory, rendering, measurement in memory and from
// frames on disk (microstep_run.h).
#include "starsim/core/parallel.h"
#include "starsim/experiments/microstep_run.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "starsim/analysis/centroid_factory.h"
#include "starsim/analysis/segment.h"
#include "starsim/core/error.h"
#include "starsim/core/rng.h"
#include "starsim/io/csv.h"
#include "starsim/io/frames.h"
#include "starsim/io/output_dir.h"
#include "starsim/optics/camera.h"
#include "starsim/render/scene.h"
#include "text_util.h"

namespace starsim::experiments {

namespace {

constexpr double kDeg = M_PI / 180.0;

// The PSF spec of a run (the base PSF, or its Gaussian sigma overridden).
scene::PsfSpec run_psf(const MicrostepScenario& s, const RunSpec& run) {
  scene::PsfSpec p = s.base.psf;
  if (run.psf_sigma_px) {
    p.gaussian = optics::GaussianParams::circular(*run.psf_sigma_px);
    p.field.base_sigma_px = *run.psf_sigma_px;
  }
  return p;
}

}  // namespace

FieldPoint run_field_point(const RunSpec& run) {
  const auto [x, y] = run_start_deg(run);
  return {x, y};
}

optics::PsfPtr run_psf_model(const MicrostepScenario& s, const RunSpec& run) {
  const FieldPoint f = run_field_point(run);
  return scene::build_psf(run_psf(s, run), f.x_deg, f.y_deg);
}

namespace {

std::uint32_t frame_index(const MicrostepScenario& s, const RunSpec& run, int position, int frame) {
  const std::uint64_t per_run = std::uint64_t(s.microstep.positions) * std::uint64_t(s.microstep.frames_per_position);
  const std::uint64_t k = std::uint64_t(run.index) * per_run +
                          std::uint64_t(position) * std::uint64_t(s.microstep.frames_per_position) + std::uint64_t(frame);
  if (k > 0xffffffffull)
    throw InputError(s.base.file + ": runs x positions x frames_per_position exceed 2^32 frames");
  return std::uint32_t(k);
}

// Mean and standard error of the good centroids of one position (the same
// arithmetic for simulated and for disk frames).
void summarize(const std::vector<analysis::Centroid>& cs, PositionRecord& r, int& saturated) {
  double sx = 0, sy = 0, sf = 0;
  int n = 0;
  for (const auto& c : cs) {
    if (!c.ok()) {
      ++r.frames_failed;
      continue;
    }
    if (c.flags & analysis::kCentroidSaturated) ++saturated;
    sx += c.x;
    sy += c.y;
    sf += c.flux;
    ++n;
  }
  r.frames_ok = n;
  if (n == 0) return;
  r.mean_x = sx / n;
  r.mean_y = sy / n;
  r.flux = sf / n;
  if (n > 1) {
    double vx = 0, vy = 0;
    for (const auto& c : cs) {
      if (!c.ok()) continue;
      vx += (c.x - r.mean_x) * (c.x - r.mean_x);
      vy += (c.y - r.mean_y) * (c.y - r.mean_y);
    }
    r.stderr_x = std::sqrt(vx / (n - 1) / n);
    r.stderr_y = std::sqrt(vy / (n - 1) / n);
  }
}

[[noreturn]] void no_centroid(const std::string& where, const RunSpec& run, const PositionRecord& r,
                              std::uint32_t flags) {
  throw InputError(where + ": run '" + run.name + "' position " + std::to_string(r.position) +
                   ": no frame gave a centroid (" + analysis::describe_centroid_flags(flags) +
                   "); check centroid.threshold_dn and the star brightness");
}

void finish_steps(MeasuredRun& m) {
  const auto& p = m.positions;
  if (p.size() >= 2) {
    m.step_x_px = (p.back().true_x - p.front().true_x) / double(p.size() - 1);
    m.step_y_px = (p.back().true_y - p.front().true_y) / double(p.size() - 1);
  }
}

}  // namespace

// ---- geometry ------------------------------------------------------------------

std::vector<TurntablePosition> trajectory(const MicrostepScenario& s, const RunSpec& run) {
  const optics::Camera cam = s.base.camera_model();
  const double c = std::cos(run.direction_deg * kDeg), sn = std::sin(run.direction_deg * kDeg);
  auto [fx0, fy0] = run_start_deg(run);
  if (run.start_ux || run.start_uy) {
    // Nudge the start (by less than a pixel) to the requested sub-pixel position.
    const optics::PixelPosition p = cam.project(fx0, fy0);
    const double x = run.start_ux ? std::floor(p.x_px) + *run.start_ux : p.x_px;
    const double y = run.start_uy ? std::floor(p.y_px) + *run.start_uy : p.y_px;
    const optics::FieldAngles fa = cam.field_angles(x, y);
    fx0 = fa.x_deg;
    fy0 = fa.y_deg;
  }
  const double step_deg = run_step_arcsec(s.microstep, run) / 3600.0;
  const double sigma_deg = s.microstep.turntable_error_arcsec / 3600.0;
  std::vector<TurntablePosition> out(std::size_t(s.microstep.positions));
  for (int i = 0; i < s.microstep.positions; ++i) {
    TurntablePosition& t = out[std::size_t(i)];
    t.commanded_x_deg = fx0 + i * step_deg * c;
    t.commanded_y_deg = fy0 + i * step_deg * sn;
    double ex = 0, ey = 0;
    if (sigma_deg > 0) {
      CounterRng rng(s.base.seed, Stream::Turntable, std::uint32_t(run.index), std::uint64_t(i));
      ex = sigma_deg * rng.normal();
      ey = sigma_deg * rng.normal();
    }
    t.actual_x_deg = t.commanded_x_deg + ex;
    t.actual_y_deg = t.commanded_y_deg + ey;
  }
  return out;
}

Window run_window(const MicrostepScenario& s, const std::vector<TurntablePosition>& traj) {
  const optics::Camera cam = s.base.camera_model();
  double x_lo = 1e300, x_hi = -1e300, y_lo = 1e300, y_hi = -1e300;
  for (const auto& t : traj) {
    const auto p = cam.project(t.actual_x_deg, t.actual_y_deg);
    x_lo = std::min(x_lo, p.x_px);
    x_hi = std::max(x_hi, p.x_px);
    y_lo = std::min(y_lo, p.y_px);
    y_hi = std::max(y_hi, p.y_px);
  }
  const int w = s.microstep.window_px;
  const int W = s.base.detector.sensor.width_px, H = s.base.detector.sensor.height_px;
  const double cx = 0.5 * (x_lo + x_hi), cy = 0.5 * (y_lo + y_hi);
  if (!(cx >= 0 && cx <= W - 1 && cy >= 0 && cy <= H - 1))
    throw InputError(s.base.file + ": the micro-step trajectory (centre at pixel " + detail::fixed(cx, 1) + ", " +
                     detail::fixed(cy, 1) + ") leaves the " + std::to_string(W) + " x " + std::to_string(H) +
                     " frame: move the run's start (tilt_deg or field_x_deg / field_y_deg) inwards");
  Window win{int(std::lround(cx)) - w / 2, int(std::lround(cy)) - w / 2, w, w};
  win.x0 = std::clamp(win.x0, 0, W - w);
  win.y0 = std::clamp(win.y0, 0, H - w);
  if (x_hi - x_lo > w - 4 || y_hi - y_lo > w - 4)
    throw InputError(s.base.file + ": key 'microstep.window_px': the star travels " +
                     detail::fixed(std::max(x_hi - x_lo, y_hi - y_lo), 1) + " px, more than the " +
                     std::to_string(w) + " px window allows");
  return win;
}

// ---- measuring frames ------------------------------------------------------------

FrameMeasurer::FrameMeasurer(const MicrostepScenario& s) : settings_(s.centroid) {
  if (settings_.threshold != ThresholdRule::KSigma) fixed_ = analysis::make_centroider(settings_.params);
}

analysis::Centroid FrameMeasurer::measure(const ImageF& img) const {
  std::unique_ptr<analysis::Centroider> per_frame;
  const analysis::Centroider* c = fixed_.get();
  if (!c) {
    // threshold = level + k sigma from this frame's background (segment.h).
    analysis::BackgroundParams bp;
    bp.border_px = std::max(1, std::min(img.width(), img.height()) / 8);
    const analysis::Background bg = analysis::estimate_background(img, bp);
    const double thr = bg.level_dn + settings_.k_sigma * bg.sigma_dn;
    analysis::CentroiderParams p = settings_.params;
    std::visit([&](auto& q) {
      if constexpr (requires { q.threshold_dn; }) q.threshold_dn = thr;
    }, p);
    per_frame = analysis::make_centroider(p);
    c = per_frame.get();
  }
  Window roi = img.window();
  if (settings_.roi_half_px > 0 && !img.empty()) {
    // Centre: the pixel with the largest 3x3 sum (first in raster order on ties).
    double best = -1e300;
    int bx = 0, by = 0;
    for (int y = 0; y < img.height(); ++y)
      for (int x = 0; x < img.width(); ++x) {
        double sum = 0;
        for (int j = std::max(0, y - 1); j <= std::min(img.height() - 1, y + 1); ++j)
          for (int i = std::max(0, x - 1); i <= std::min(img.width() - 1, x + 1); ++i) sum += img(i, j);
        if (sum > best) {
          best = sum;
          bx = x;
          by = y;
        }
      }
    roi = analysis::square_window(bx + img.origin_x(), by + img.origin_y(), settings_.roi_half_px)
              .intersect(img.window());
  }
  return c->compute(img, roi);
}

// ---- rendering ------------------------------------------------------------------

namespace {

// The frames of a run through the one render path (render::Scene): per
// turntable position a scene of the scenario's parts and one star (the
// stepped star), its expected electrons on the run window, then the detector.
struct RunRenderer {
  const MicrostepScenario& s;
  const RunSpec& run;
  const std::vector<TurntablePosition>& traj;
  render::Scene base;  // the scenario's parts, no star yet
  const detector::Detector& det;
  Window win;
  detector::FixedPattern fp;

  optics::PsfPtr star_psf;
  double radius_px = 0;  // the star's window half-size (render::window_size), once per run

  RunRenderer(const MicrostepScenario& sc, const RunSpec& r, const std::vector<TurntablePosition>& t)
      : s(sc), run(r), traj(t), base(render::SceneParts::of(sc.base), {}), det(base.detector()),
        win(run_window(sc, t)), fp(det.fixed_pattern(sc.base.seed, win)) {
    star_psf = run_psf_model(sc, r);
    radius_px = render::window_radius_px(*star_psf, sc.base.render);
  }
  const optics::Camera& cam() const { return base.camera(); }

  // Calls emit(frame, image) for each frame of position i (in order).
  template <class F>
  void frames(int i, F&& emit) const {
    const TurntablePosition& t = traj[std::size_t(i)];
    const optics::PixelPosition p = cam().project(t.actual_x_deg, t.actual_y_deg);
    const render::Scene scene =
        base.with_stars({render::point_star(p.x_px, p.y_px,
                                            s.microstep.electrons * cam().relative_illumination(t.actual_x_deg, t.actual_y_deg),
                                            star_psf, radius_px)});
    const ImageD expected = scene.expected_electrons(win);
    const detector::Detector& d = scene.detector();
    const int nf = s.microstep.frames_per_position;
    switch (s.microstep.image) {
      case ImageKind::Dn:
        for (int f = 0; f < nf; ++f)
          emit(f, d.expose(expected, s.base.exposure_s, s.base.seed, frame_index(s, run, i, f), &fp));
        break;
      case ImageKind::MeanDn: {
        const ImageF img = d.noise_free_dn(expected, s.base.exposure_s, s.base.seed, &fp);
        for (int f = 0; f < nf; ++f) emit(f, img);
        break;
      }
      case ImageKind::MeanElectrons: {
        const ImageF img = convert<float>(d.mean_electrons(expected, s.base.exposure_s, s.base.seed, &fp));
        for (int f = 0; f < nf; ++f) emit(f, img);
        break;
      }
    }
  }
};

}  // namespace

std::vector<ImageF> render_position(const MicrostepScenario& s, const RunSpec& run,
                                    const std::vector<TurntablePosition>& traj, int position) {
  const RunRenderer r(s, run, traj);
  std::vector<ImageF> out;
  r.frames(position, [&](int, ImageF img) { out.push_back(std::move(img)); });
  return out;
}

double run_flux_kept(const MicrostepScenario& s, const RunSpec& run) {
  const std::vector<TurntablePosition> traj = trajectory(s, run);
  const RunRenderer r(s, run, traj);
  const optics::PixelPosition p = r.cam().project(traj.front().actual_x_deg, traj.front().actual_y_deg);
  return render::flux_fraction_on(*r.star_psf, p.x_px, p.y_px, render::star_window(p.x_px, p.y_px, r.radius_px, r.win));
}

MeasuredRun simulate_run(const MicrostepScenario& s, const RunSpec& run, const PositionTick& tick) {
  const std::vector<TurntablePosition> traj = trajectory(s, run);
  const RunRenderer r(s, run, traj);
  const FrameMeasurer measurer(s);
  MeasuredRun m;
  m.spec = run;
  m.source = "simulated";
  m.positions.resize(traj.size());
  std::vector<int> saturated(traj.size(), 0);
  std::vector<std::uint32_t> flags(traj.size(), 0);
  starsim::parallel_for(std::size_t(0), traj.size(), [&](std::size_t i) {
    std::vector<analysis::Centroid> cs;
    cs.reserve(std::size_t(s.microstep.frames_per_position));
    r.frames(int(i), [&](int, const ImageF& img) { cs.push_back(measurer.measure(img)); });
    PositionRecord& rec = m.positions[i];
    rec.position = int(i);
    rec.angle_x_deg = traj[i].actual_x_deg;
    rec.angle_y_deg = traj[i].actual_y_deg;
    const auto p = r.cam().project(rec.angle_x_deg, rec.angle_y_deg);
    rec.true_x = p.x_px;
    rec.true_y = p.y_px;
    summarize(cs, rec, saturated[i]);
    for (const auto& c : cs) flags[i] |= c.flags;
    if (tick) tick();
  });
  for (std::size_t i = 0; i < traj.size(); ++i) {
    if (m.positions[i].frames_ok == 0) no_centroid(s.base.file, run, m.positions[i], flags[i]);
    m.saturated_frames += saturated[i];
  }
  finish_steps(m);
  return m;
}

// ---- frames on disk ---------------------------------------------------------------

std::filesystem::path write_run_frames(const MicrostepScenario& s, const RunSpec& run,
                                       const std::filesystem::path& folder, const std::string& format) {
  const io::FrameWriter& writer = io::frame_writer(format, "frame format");
  const std::vector<TurntablePosition> traj = trajectory(s, run);
  const RunRenderer r(s, run, traj);
  io::OutputDir out(folder);
  io::FrameMeta meta;
  if (s.microstep.image == ImageKind::MeanElectrons) {
    meta.adc_bits = 0;
    meta.bunit = "electron";
  } else {
    meta.adc_bits = s.base.detector.adc.adc_bits;
    meta.gain_e_per_dn = s.base.detector.adc.gain_e_per_dn;
    meta.read_noise_e = s.base.detector.noise.read_noise_e;
    meta.saturate_dn = r.det.saturation_dn();
  }
  meta.exposure_s = s.base.exposure_s;
  meta.seed = s.base.seed;
  meta.date_utc = "2017-07-17T00:00:00";  // fixed: reruns give identical files
  meta.extras["run"] = run.name;
  std::ostringstream csv;
  csv << "# starsim micro-step run '" << run.name << "': one row per frame; angles are the actual\n"
      << "# turntable field angles (deg); origin = full-frame pixel of the file's pixel (0, 0)\n"
      << "position,frame,angle_x_deg,angle_y_deg,file,origin_x,origin_y\n";
  for (int i = 0; i < int(traj.size()); ++i) {
    r.frames(i, [&](int f, const ImageF& img) {
      char name[64];
      std::snprintf(name, sizeof name, "p%03d_f%02d%s", i, f, std::string(writer.extension).c_str());
      io::FrameMeta fm = meta;
      fm.frame = std::int64_t(frame_index(s, run, i, f));
      io::write_frame(out.path(name), img, fm);
      csv << i << ',' << f << ',' << detail::round_trip(traj[std::size_t(i)].actual_x_deg) << ','
          << detail::round_trip(traj[std::size_t(i)].actual_y_deg) << ',' << name << ',' << img.origin_x() << ','
          << img.origin_y() << '\n';
    });
  }
  io::write_text_atomic(out.path("angles.csv"), csv.str());
  out.commit();
  return folder / "angles.csv";
}

MeasuredRun measure_run_from_disk(const MicrostepScenario& s, const RunSpec& run,
                                  const std::filesystem::path& csv_path) {
  const io::CsvTable t = io::read_csv(csv_path);
  const std::size_t c_pos = t.column("position"), c_ax = t.column("angle_x_deg"), c_ay = t.column("angle_y_deg"),
                    c_file = t.column("file");
  const bool has_origin = t.has_column("origin_x") || t.has_column("origin_y");
  const std::size_t c_ox = has_origin ? t.column("origin_x") : 0, c_oy = has_origin ? t.column("origin_y") : 0;
  auto where = [&](std::size_t row) { return csv_path.string() + ":" + std::to_string(t.line(row)); };
  // Rows grouped by position index, in file order within a position.
  std::map<long long, std::vector<std::size_t>> groups;
  for (std::size_t row = 0; row < t.rows(); ++row) groups[t.integer_in(row, c_pos, 0, 100000000)].push_back(row);
  if (groups.size() < 3)
    throw InputError(csv_path.string() + ": " + std::to_string(groups.size()) +
                     " turntable position(s); a micro-step run needs at least 3");
  const std::filesystem::path dir = csv_path.has_parent_path() ? csv_path.parent_path() : ".";
  const optics::Camera cam = s.base.camera_model();
  const FrameMeasurer measurer(s);
  MeasuredRun m;
  m.spec = run;
  m.source = csv_path.string();
  int w0 = -1, h0 = -1;
  std::string first_file;
  for (const auto& [pos, rows] : groups) {
    PositionRecord rec;
    rec.position = int(pos);
    std::vector<analysis::Centroid> cs;
    std::uint32_t flags = 0;
    double ax = t.number(rows[0], c_ax), ay = t.number(rows[0], c_ay);
    bool same = true;
    double sx = 0, sy = 0;
    for (std::size_t row : rows) {
      const double x = t.number(row, c_ax), y = t.number(row, c_ay);
      if (!std::isfinite(x) || !std::isfinite(y)) throw InputError(where(row) + ": angles must be finite");
      same = same && x == ax && y == ay;
      sx += x;
      sy += y;
      const std::string& file = t.text(row, c_file);
      if (file.empty()) throw InputError(where(row) + ": column 'file' is empty");
      std::filesystem::path fp(file);
      if (fp.is_relative()) fp = dir / fp;
      if (!std::filesystem::exists(fp)) throw InputError(where(row) + ": frame file '" + fp.string() + "' does not exist");
      ImageF img;
      try {
        img = io::read_frame(fp);
      } catch (const InputError& e) {
        throw InputError(where(row) + ": " + e.what());
      }
      if (w0 < 0) {
        w0 = img.width();
        h0 = img.height();
        first_file = fp.string();
      } else if (img.width() != w0 || img.height() != h0) {
        throw InputError(where(row) + ": frame '" + fp.string() + "' is " + std::to_string(img.width()) + " x " +
                         std::to_string(img.height()) + " px, the run's first frame '" + first_file + "' is " +
                         std::to_string(w0) + " x " + std::to_string(h0));
      }
      if (has_origin) {
        // The file's window must lie inside the sensor (so every full-frame index fits).
        const auto& sensor = s.base.detector.sensor;
        img.set_origin(int(t.integer_in(row, c_ox, 0, sensor.width_px - img.width())),
                       int(t.integer_in(row, c_oy, 0, sensor.height_px - img.height())));
      }
      cs.push_back(measurer.measure(img));
      flags |= cs.back().flags;
    }
    if (!same) {
      ax = sx / double(rows.size());
      ay = sy / double(rows.size());
    }
    rec.angle_x_deg = ax;
    rec.angle_y_deg = ay;
    const auto p = cam.project(ax, ay);
    rec.true_x = p.x_px;
    rec.true_y = p.y_px;
    summarize(cs, rec, m.saturated_frames);
    if (rec.frames_ok == 0) no_centroid(where(rows[0]), run, rec, flags);
    m.positions.push_back(rec);
  }
  finish_steps(m);
  return m;
}

MeasuredRun measure_run(const MicrostepScenario& s, const RunSpec& run, const PositionTick& tick) {
  return run.frames_csv.empty() ? simulate_run(s, run, tick) : measure_run_from_disk(s, run, run.frames_csv);
}

analysis::AxisRun MeasuredRun::axis_run(analysis::Axis a) const {
  analysis::AxisRun r;
  r.axis = a;
  bool errors = true;
  for (const auto& p : positions) {
    const bool x = a == analysis::Axis::X;
    r.position.push_back(x ? p.mean_x : p.mean_y);
    r.truth.push_back(x ? p.true_x : p.true_y);
    r.across.push_back(x ? p.mean_y : p.mean_x);
    const double se = x ? p.stderr_x : p.stderr_y;
    r.std_error.push_back(se);
    errors = errors && se > 0.0;
  }
  if (!errors) r.std_error.clear();  // identical frames (noise-free) or one frame per position
  return r;
}

}  // namespace starsim::experiments
