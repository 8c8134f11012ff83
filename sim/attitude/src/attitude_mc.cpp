// The attitude Monte Carlo (attitude_mc.h).
#include "starsim/attitude/attitude_mc.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <numbers>
#include <sstream>

#include "starsim/analysis/attitude_solve.h"
#include "starsim/analysis/compensation_field.h"
#include "starsim/analysis/compensation_integrated.h"
#include "starsim/analysis/compensation_json.h"
#include "starsim/analysis/compensation_series.h"
#include "starsim/analysis/extract.h"
#include "starsim/analysis/star_id.h"
#include "starsim/core/error.h"
#include "starsim/core/parallel.h"
#include "starsim/experiments/microstep_run.h"
#include "starsim/experiments/microstep_study.h"
#include "starsim/experiments/svg_plot.h"
#include "starsim/io/output_dir.h"
#include "starsim/io/svg_raster.h"
#include "starsim/io/table.h"
#include "starsim/scene/scenario.h"

namespace starsim::attitude {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kArcsecPerRad = 180.0 * 3600.0 / std::numbers::pi;

Eigen::Matrix3d to_eigen(const sky::Mat3& m) {
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = m[std::size_t(r)][std::size_t(c)];
  return e;
}

// A model as a position-domain correction of one axis: step-domain fits
// (polynomial, sine, fourier) integrated (compensation_integrated.h), with
// the "linear" form where the "measured" one is refused (as microstep does).
analysis::ModelPtr position_model(const analysis::ModelPtr& m, const std::string& form, std::string& note) {
  if (!m || m->domain() == analysis::Domain::Position) return m;
  const auto series = std::dynamic_pointer_cast<const analysis::SeriesModel>(m);
  if (!series) return nullptr;
  analysis::IntegrationParams ip;
  ip.form = form;
  try {
    return analysis::integrate_step_model(series, ip);
  } catch (const ParamError& e) {
    if (e.key() != "form" || form == "linear") throw;
    note = "integrated in the linear form (the measured form needs a monotonic step map)";
    ip.form = "linear";
    return analysis::integrate_step_model(series, ip);
  }
}

struct Source {  // a measured star of one frame
  double x = 0, y = 0, sigma_rad = 0;
  int truth = -1;  // index into the frame's truth of the star it was rightly identified as, else -1
};

struct Solve {  // one attitude solution
  bool ok = false;
  int stars = 0;
  Eigen::Vector3d err = Eigen::Vector3d::Zero();  // arcsec
  Eigen::Vector3d sigma = Eigen::Vector3d::Zero();  // covariance, arcsec
};

struct FrameResult {
  int detected = 0, measured = 0, matched = 0, false_ids = 0, triangles = 0;
  bool identified = false;
  double ra = 0, dec = 0, roll = 0;
  // [model][limit]
  std::vector<std::vector<Solve>> solves;
  // [model]: centroid errors of the correctly identified stars, px.
  std::vector<std::vector<double>> cx, cy;
  // Per such star (same order): catalogue V, solution weight 1/sigma^2 (rad^-2), distance from the principal point (px).
  std::vector<double> mag, w, rad;
};

double mean(const std::vector<double>& v);
double stdev(const std::vector<double>& v);

// Errors of a set of solutions: both cross-boresight axes pooled (c), each (xs, ys), roll (z), star counts (n).
struct Pooled {
  std::vector<double> c, xs, ys, z, n;
  void add(const Solve& so) {
    c.push_back(so.err[0]);
    c.push_back(so.err[1]);
    xs.push_back(so.err[0]);
    ys.push_back(so.err[1]);
    z.push_back(so.err[2]);
    n.push_back(so.stars);
  }
  // Noise per axis, pooled over x and y: the spread about each axis's own mean.
  double cross_noise() const {
    const double a = stdev(xs), b = stdev(ys);
    return std::sqrt(0.5 * (a * a + b * b));
  }
};

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? std::nan("") : s / double(v.size());
}
double stdev(const std::vector<double>& v) {
  if (v.size() < 2) return std::nan("");
  const double m = mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / double(v.size() - 1));
}
double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? std::nan("") : std::sqrt(s / double(v.size()));
}

// The standard deviation of the values within 5 robust sigmas (1.4826 x the
// median absolute deviation) of the median: the spread of the bulk, S-curves
// included, without the few blends far off.
double clipped_sigma(std::vector<double> v) {
  if (v.size() < 2) return std::nan("");
  auto med = [](std::vector<double> a) {
    std::sort(a.begin(), a.end());
    const std::size_t n = a.size();
    return n % 2 ? a[n / 2] : 0.5 * (a[n / 2 - 1] + a[n / 2]);
  };
  const double m = med(v);
  std::vector<double> d(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) d[i] = std::fabs(v[i] - m);
  const double cut = 5 * 1.4826 * med(d);
  std::vector<double> kept;
  for (double x : v)
    if (std::fabs(x - m) <= cut) kept.push_back(x);
  return stdev(kept);
}

std::string fmt(double v, int prec = 3) {
  if (!std::isfinite(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

// What the calibration gives the Monte Carlo: "none" first, each fitted
// model as a position correction, and the field-dependent model last.
struct Models {
  std::vector<std::string> names;
  std::vector<analysis::CorrectionSet> sets;  // per name ("field": empty, evaluated per star)
  std::vector<std::string> notes;
  std::shared_ptr<const analysis::FieldModel> field_x, field_y;
  std::size_t field_index = 0;  // names.size() without a field model
};

const char* const kColours[] = {"#222222", "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b"};

// The calibration: the micro-step runs on this sensor and their models.
Models fit_models(const AttitudeMcScenario& s, const experiments::MicrostepScenario& cal, const Monitor& monitor) {
  const experiments::MicrostepResults fit = experiments::compute_microstep(cal, monitor);
  Models out;
  std::vector<std::string>& names = out.names;
  std::vector<analysis::CorrectionSet>& sets = out.sets;
  std::vector<std::string>& notes = out.notes;
  names = {"none"};
  sets.resize(1);
  for (const auto& m : s.mc.models) {
    analysis::CorrectionSet set;
    for (const analysis::Axis a : {analysis::Axis::X, analysis::Axis::Y}) {
      const experiments::AxisModels* am = fit.models(a);
      if (!am || !am->models.count(m)) continue;
      std::string note;
      const analysis::ModelPtr pm = position_model(am->models.at(m), cal.compensation.form, note);
      if (!note.empty()) notes.push_back(m + " (" + std::string(a == analysis::Axis::X ? "x" : "y") + "): " + note);
      (a == analysis::Axis::X ? set.x : set.y) = pm;
    }
    if (!set.x && !set.y) {
      notes.push_back(m + ": not fitted by the calibration (no run along x or y fits it): left out");
      continue;
    }
    names.push_back(m);
    sets.push_back(set);
  }
  // The field-dependent position model: one joint fit per axis over every
  // run along it (calibration or evaluation), each at its start field point.
  std::shared_ptr<const analysis::FieldModel>&field_x = out.field_x, &field_y = out.field_y;
  if (s.mc.field_model) {
    const optics::Camera cam0 = s.map.base.camera_model();
    for (const analysis::Axis a : {analysis::Axis::X, analysis::Axis::Y}) {
      std::vector<analysis::FieldRun> runs;
      for (const auto& r : fit.runs) {
        const analysis::AxisSeries* series = r.axis(a);
        const double d = r.measured.spec.direction_deg;
        if (!series || std::fabs(d - (a == analysis::Axis::X ? 0.0 : 90.0)) > 1e-9) continue;
        const auto pt = experiments::run_start_deg(r.measured.spec);
        runs.push_back({series, pt[0], pt[1]});
      }
      analysis::FieldFitParams fp;
      fp.method = "position";
      fp.series.method = "fourier";
      fp.series.order = cal.compensation.order;
      fp.series.harmonics = cal.compensation.harmonics;
      fp.field_degree = s.mc.field_degree;
      const double fov_x = std::atan(0.5 * cam0.frame().width_px / cam0.focal_length_px()) / kDeg;  // half-width, deg
      fp.scale_x_deg = fov_x;
      fp.scale_y_deg = fov_x;
      try {
        (a == analysis::Axis::X ? field_x : field_y) = analysis::fit_field_model(runs, fp);
      } catch (const ParamError& e) {
        throw InputError(s.calibration.base.file + ": fitting the field-dependent model along " +
                         std::string(a == analysis::Axis::X ? "x" : "y") + ": key '" + e.key() + "': " + e.reason());
      }
    }
    names.push_back("field");
    sets.emplace_back();  // evaluated per star
  }
  out.field_index = s.mc.field_model ? names.size() - 1 : names.size();
  return out;
}

std::vector<Eigen::Vector3d> catalogue_directions(const sky::Catalogue& c) {
  std::vector<Eigen::Vector3d> dirs;
  for (const auto& st : c.stars) {
    const sky::Vec3 v = sky::radec_to_vector(st.ra_deg, st.dec_deg);
    dirs.emplace_back(v[0], v[1], v[2]);
  }
  return dirs;
}

// One attitude of the Monte Carlo: the star map at it, extraction, the
// calibration's centroider around each clean source, lost-in-space
// identification, and the attitude from the stars as measured and as each
// model corrects them, at each magnitude limit.
class FrameSolver {
 public:
  FrameSolver(const AttitudeMcScenario& s, const experiments::MicrostepScenario& cal, const starmap::Starmap& map,
              const Models& models, std::uint64_t seed)
      : s_(s), map_(map), models_(models), seed_(seed), base_(map.scene()), det_(base_.detector()),
        cam_(base_.camera()), W_(base_.frame().width), H_(base_.frame().height), f_px_(cam_.focal_length_px()),
        fixed_(det_.fixed_pattern(seed, base_.frame())), dirs_(catalogue_directions(map.catalogue())),
        index_(dirs_, std::min(90.0, diagonal_deg() + 0.5)), measurer_(cal), half_(cal.microstep.window_px / 2) {
    idp_.tolerance_arcsec = s.mc.tolerance_arcsec;
    xp_.k_sigma = s.mc.k_sigma;
    xp_.min_area_px = s.mc.min_area_px;
    xp_.gain_e_per_dn = det_.params().adc.gain_e_per_dn;
    xp_.saturation_dn = det_.saturation_dn();
    xp_.centroider = analysis::CogParams{};  // positions come from the calibration's centroider
  }

  // The unit direction of a pixel position in the camera frame.
  Eigen::Vector3d direction(double x, double y) const {
    const optics::FieldAngles fa = cam_.field_angles(x, y);
    return Eigen::Vector3d(std::tan(fa.x_deg * kDeg), std::tan(fa.y_deg * kDeg), 1.0).normalized();
  }

  FrameResult solve(int k) const {
    const auto& s = s_;
    const auto& map = map_;
    const auto& base = base_;
    const auto& cam = cam_;
    const auto& fixed = fixed_;
    const auto& stars = map_.catalogue().stars;
    const auto& dirs = dirs_;
    const auto& index = index_;
    const auto& idp = idp_;
    const auto& measurer = measurer_;
    const auto& xp = xp_;
    const auto& sets = models_.sets;
    const auto& field_x = models_.field_x;
    const auto& field_y = models_.field_y;
    const int half = half_;
    const double f_px = f_px_;
    const std::uint64_t seed = seed_;
    const std::size_t M = models_.names.size(), L = s.mc.mag_limits.size(), main = L - 1;
    const std::size_t field_index = models_.field_index;
    auto direction = [this](double x, double y) { return this->direction(x, y); };
    FrameResult r;
    r.solves.assign(M, std::vector<Solve>(L));
    r.cx.assign(M, {});
    r.cy.assign(M, {});
    starmap::StarmapFrame f = map.frame(k, seed);
    const sky::Pointing pt = f.attitude.pointing();
    r.ra = pt.ra_deg;
    r.dec = pt.dec_deg;
    r.roll = pt.roll_deg;
    ImageF dn(base.frame());
    base.with_stars(f.stars).render_into(dn, std::uint32_t(k), seed, &fixed);
    const analysis::Extraction ex = analysis::extract(dn, xp);
    r.detected = int(ex.sources.size());

    // The calibration's centroider in a window around each clean source.
    std::vector<Source> src;
    for (const auto& so : ex.sources) {
      if (so.flags & (analysis::kSourceSaturated | analysis::kSourceFrameEdge | analysis::kSourceDeblended)) continue;
      const Window w = analysis::square_window(so.peak_x, so.peak_y, half);
      if (w.intersect(dn.window()) != w) continue;
      const analysis::Centroid c = measurer.measure(crop(dn, w));
      if (!c.ok()) continue;
      Source q;
      q.x = c.x;
      q.y = c.y;
      const double sp = std::sqrt(0.5 * (c.sigma_x * c.sigma_x + c.sigma_y * c.sigma_y));
      q.sigma_rad = (std::isfinite(sp) && sp > 0 ? sp : 0.05) / f_px;
      src.push_back(q);
    }
    r.measured = int(src.size());
    std::vector<Eigen::Vector3d> obs;
    std::vector<double> sig;
    for (const auto& q : src) {
      obs.push_back(direction(q.x, q.y));
      sig.push_back(q.sigma_rad);
    }
    const analysis::Identification id = analysis::identify_lost_in_space(obs, sig, index, idp);
    r.identified = id.ok;
    r.triangles = id.triangles_tried;
    r.matched = id.matched;
    if (!id.ok) return r;
    // A false identification: the catalogue star it was taken for is not within 2 px of the centroid.
    std::map<std::int64_t, std::size_t> truth_of_id;
    for (std::size_t t = 0; t < f.truth.size(); ++t) truth_of_id[f.truth[t].id] = t;
    std::vector<char> right(src.size(), 0);
    for (std::size_t m = 0; m < src.size(); ++m) {
      const int c = id.catalogue[m];
      if (c < 0) continue;
      const auto it = truth_of_id.find(stars[std::size_t(c)].id);
      right[m] = it != truth_of_id.end() &&
                 std::hypot(f.truth[it->second].x_px - src[m].x, f.truth[it->second].y_px - src[m].y) < 2.0;
      if (!right[m]) ++r.false_ids;
      if (right[m]) src[m].truth = int(it->second);
    }
    const Eigen::Matrix3d truth = to_eigen(f.attitude.matrix());
    std::vector<analysis::Point2> pts(src.size());
    for (std::size_t m = 0; m < src.size(); ++m) pts[m] = {src[m].x, src[m].y};
    for (std::size_t mi = 0; mi < M; ++mi) {
      std::vector<analysis::Point2> corr;
      if (mi == 0) {
        corr = pts;
      } else if (mi == field_index) {
        // The field model at each star's field angles.
        for (const auto& q : pts) {
          const optics::FieldAngles fa = cam.field_angles(q.x, q.y);
          const analysis::CorrectionSet here{field_x->at(fa.x_deg, fa.y_deg), field_y->at(fa.x_deg, fa.y_deg)};
          const analysis::Point2 one[1] = {q};
          corr.push_back(analysis::compensate(here, one)[0]);
        }
      } else {
        corr = analysis::compensate(sets[mi], pts);
      }
      for (std::size_t li = 0; li < L; ++li) {
        std::vector<Eigen::Vector3d> b, ref;
        std::vector<double> sg;
        for (std::size_t m = 0; m < src.size(); ++m) {
          const int c = id.catalogue[m];
          if (c < 0 || stars[std::size_t(c)].vmag > s.mc.mag_limits[li]) continue;
          b.push_back(direction(corr[m].x, corr[m].y));
          ref.push_back(dirs[std::size_t(c)]);
          sg.push_back(src[m].sigma_rad);
        }
        Solve& so = r.solves[mi][li];
        so.stars = int(b.size());
        if (b.size() < 3) continue;
        const analysis::AttitudeSolution a = analysis::solve_attitude(b, ref, sg);
        if (!a.ok) continue;
        so.ok = true;
        so.err = analysis::attitude_error(a.rotation, truth) * kArcsecPerRad;
        for (int ax = 0; ax < 3; ++ax) so.sigma[ax] = std::sqrt(a.covariance(ax, ax)) * kArcsecPerRad;
      }
      // Centroid errors of the correctly identified stars against their truth (per axis).
      for (std::size_t m = 0; m < src.size(); ++m) {
        if (!right[m] || stars[std::size_t(id.catalogue[m])].vmag > s.mc.mag_limits[main]) continue;
        const auto& t = f.truth[std::size_t(src[m].truth)];
        r.cx[mi].push_back(corr[m].x - t.x_px);
        r.cy[mi].push_back(corr[m].y - t.y_px);
        if (mi == 0) {
          r.mag.push_back(stars[std::size_t(id.catalogue[m])].vmag);
          r.w.push_back(1.0 / (src[m].sigma_rad * src[m].sigma_rad));
          r.rad.push_back(std::hypot(src[m].x - cam.principal_x_px(), src[m].y - cam.principal_y_px()));
        }
      }
    }
    return r;
  }

  double focal_length_px() const { return f_px_; }
  int width_px() const { return W_; }

 private:
  double diagonal_deg() const {
    const Eigen::Vector3d a = direction(-0.5, -0.5), b = direction(W_ - 0.5, H_ - 0.5);
    return std::atan2(a.cross(b).norm(), a.dot(b)) / kDeg;
  }

  const AttitudeMcScenario& s_;
  const starmap::Starmap& map_;
  const Models& models_;
  std::uint64_t seed_;
  const render::Scene& base_;
  const detector::Detector& det_;
  const optics::Camera& cam_;
  int W_, H_;
  double f_px_;
  detector::FixedPattern fixed_;
  std::vector<Eigen::Vector3d> dirs_;
  analysis::StarCatalogIndex index_;
  experiments::FrameMeasurer measurer_;
  int half_;
  analysis::StarIdParams idp_;
  analysis::ExtractParams xp_;
};

// ---------------------------------------------------------------- tables
// Per frame: the attitude, the counts, and each model's error (the deepest limit).
io::Table per_frame_table(const std::vector<FrameResult>& res, const Models& models, std::size_t main) {
  const auto& names = models.names;
  const std::size_t M = names.size();
  using io::ColumnType;
  std::vector<io::Column> cols = {{"frame", "", ColumnType::Integer},      {"ra_deg", "deg", ColumnType::Real},
                                  {"dec_deg", "deg", ColumnType::Real},    {"roll_deg", "deg", ColumnType::Real},
                                  {"detected", "", ColumnType::Integer},   {"measured", "", ColumnType::Integer},
                                  {"identified", "", ColumnType::Integer}, {"matched", "", ColumnType::Integer},
                                  {"false_ids", "", ColumnType::Integer},  {"triangles_tried", "", ColumnType::Integer},
                                  {"stars_used", "", ColumnType::Integer}};
  for (const char* a : {"x", "y", "z"}) cols.push_back({std::string("sigma_") + a + "_arcsec", "arcsec", ColumnType::Real});
  for (const auto& n : names)
    for (const char* a : {"x", "y", "z"}) cols.push_back({n + "_" + a + "_arcsec", "arcsec", ColumnType::Real});
  io::Table per_frame("attitudes", cols);
  for (int k = 0; k < int(res.size()); ++k) {
    const FrameResult& r = res[std::size_t(k)];
    static const Solve kNone;
    const Solve& s0 = r.solves.empty() ? kNone : r.solves[0][main];
    std::vector<io::Cell> row = {std::int64_t(k), r.ra, r.dec, r.roll, std::int64_t(r.detected), std::int64_t(r.measured),
                                 std::int64_t(r.identified), std::int64_t(r.matched), std::int64_t(r.false_ids),
                                 std::int64_t(r.triangles), std::int64_t(s0.stars)};
    for (int a = 0; a < 3; ++a) row.emplace_back(std::in_place_index<2>, s0.ok ? s0.sigma[a] : std::nan(""));
    for (std::size_t mi = 0; mi < M; ++mi) {
      const Solve& so = r.solves.empty() ? kNone : r.solves[mi][main];
      for (int a = 0; a < 3; ++a) row.emplace_back(std::in_place_index<2>, so.ok ? so.err[a] : std::nan(""));
    }
    per_frame.add_row(std::move(row));
  }
  return per_frame;
}

// Summary per model and axis (the deepest limit), with the predictions.
io::Table summary_table(const std::vector<FrameResult>& res, const Models& models, std::size_t main, double f_px,
                        int W) {
  using io::ColumnType;
  const auto& names = models.names;
  const std::size_t M = names.size();
  const double arcsec_per_px = kArcsecPerRad / f_px;
  io::Table summary("summary", {{"model", "", ColumnType::Text},
                                {"axis", "", ColumnType::Text},
                                {"frames", "", ColumnType::Integer},
                                {"bias_arcsec", "arcsec", ColumnType::Real},
                                {"noise_arcsec", "arcsec", ColumnType::Real},
                                {"rms_arcsec", "arcsec", ColumnType::Real},
                                {"covariance_arcsec", "arcsec", ColumnType::Real},
                                {"centroid_sigma_px", "px", ColumnType::Real},
                                {"liebe_arcsec", "arcsec", ColumnType::Real},
                                {"weighted_prediction_arcsec", "arcsec", ColumnType::Real},
                                {"noise_over_liebe", "", ColumnType::Real},
                                {"noise_over_weighted", "", ColumnType::Real},
                                {"noise_over_covariance", "", ColumnType::Real}});
  for (std::size_t mi = 0; mi < M; ++mi) {
    // The centroid errors' random part (their mean over the run removed: a constant offset moves every star
    // alike and shows as the attitude's bias): Liebe's E_centroid. A rotation about x moves the stars along y.
    std::vector<double> ex_all, ey_all;
    for (const auto& r : res)
      if (!r.cx.empty()) {
        ex_all.insert(ex_all.end(), r.cx[mi].begin(), r.cx[mi].end());
        ey_all.insert(ey_all.end(), r.cy[mi].begin(), r.cy[mi].end());
      }
    const double sx = stdev(ex_all), sy = stdev(ey_all);
    const double ec_axis[3] = {sy, sx, std::sqrt(0.5 * (sx * sx + sy * sy))};
    // The same centroid spread per half-magnitude bin, E(m), for the prediction with the solution's weights:
    // a weighted mean over the stars, var(theta_x) = IFOV^2 sum w^2 E_y^2 / (sum w)^2, and about the boresight
    // var(theta_z) = sum w^2 r^2 E_t^2 / (sum w r^2)^2 (least squares with the stars' weights, the field's
    // geometry otherwise neglected as in Liebe 2002).
    std::map<int, std::array<std::vector<double>, 2>> by_mag;
    for (const auto& r : res)
      for (std::size_t i = 0; i < r.mag.size() && !r.cx.empty(); ++i) {
        auto& b = by_mag[int(std::floor(2 * r.mag[i]))];
        b[0].push_back(r.cx[mi][i]);
        b[1].push_back(r.cy[mi][i]);
      }
    std::map<int, std::array<double, 2>> e_of;
    for (const auto& [k, v] : by_mag)
      e_of[k] = v[0].size() >= 5 ? std::array<double, 2>{clipped_sigma(v[0]), clipped_sigma(v[1])}
                                 : std::array<double, 2>{sx, sy};
    std::array<std::vector<double>, 3> weighted2;
    for (const auto& r : res) {
      if (r.solves.empty() || !r.solves[mi][main].ok || r.mag.size() < 3) continue;
      double sw = 0, swr2 = 0, ax = 0, ay = 0, az = 0;
      for (std::size_t i = 0; i < r.mag.size(); ++i) {
        const auto e = e_of[int(std::floor(2 * r.mag[i]))];
        const double w = r.w[i], r2 = r.rad[i] * r.rad[i];
        sw += w;
        swr2 += w * r2;
        ax += w * w * e[1] * e[1];
        ay += w * w * e[0] * e[0];
        az += w * w * r2 * 0.5 * (e[0] * e[0] + e[1] * e[1]);
      }
      weighted2[0].push_back(ax / (sw * sw) * arcsec_per_px * arcsec_per_px);
      weighted2[1].push_back(ay / (sw * sw) * arcsec_per_px * arcsec_per_px);
      weighted2[2].push_back(az / (swr2 * swr2) * kArcsecPerRad * kArcsecPerRad);
    }
    for (int a = 0; a < 3; ++a) {
      const double ec = ec_axis[a];
      std::vector<double> e, cov2, liebe2;
      for (const auto& r : res) {
        if (r.solves.empty() || !r.solves[mi][main].ok) continue;
        const Solve& so = r.solves[mi][main];
        e.push_back(so.err[a]);
        const Solve& s0 = r.solves[0][main];
        cov2.push_back(s0.sigma[a] * s0.sigma[a]);
        // Liebe 2002, eq. 1-2: cross-boresight E_c * IFOV / sqrt(N); roll atan(E_c / (0.3825 N_px)) / sqrt(N).
        const double n = so.stars;
        const double p = a < 2 ? ec * arcsec_per_px / std::sqrt(n)
                               : std::atan(ec / (0.3825 * W)) * kArcsecPerRad / std::sqrt(n);
        liebe2.push_back(p * p);
      }
      const double r_ = rms(e), cv = std::sqrt(mean(cov2)), lb = std::sqrt(mean(liebe2));
      const double noise = stdev(e), wp = std::sqrt(mean(weighted2[std::size_t(a)]));
      summary.add_row({names[mi], std::string(1, "xyz"[a]), std::int64_t(e.size()), mean(e), noise, r_, cv, ec, lb, wp,
                       noise / lb, noise / wp, noise / cv});
    }
  }
  return summary;
}

// A breakdown table and its plot: one series per model.
struct Breakdown {
  io::Table table;
  std::vector<experiments::PlotSeries> series;
};

// By number of stars (the deepest limit).
Breakdown by_stars_table(const std::vector<FrameResult>& res, const Models& models, std::size_t main) {
  using io::ColumnType;
  const auto& names = models.names;
  const std::size_t M = names.size();
  io::Table by_stars("by_stars", {{"model", "", ColumnType::Text},
                                  {"stars_min", "", ColumnType::Integer},
                                  {"stars_max", "", ColumnType::Integer},
                                  {"frames", "", ColumnType::Integer},
                                  {"mean_stars", "", ColumnType::Real},
                                  {"cross_rms_arcsec", "arcsec", ColumnType::Real},
                                  {"roll_rms_arcsec", "arcsec", ColumnType::Real},
                                  {"cross_noise_arcsec", "arcsec", ColumnType::Real},
                                  {"roll_noise_arcsec", "arcsec", ColumnType::Real}});
  const int bins[][2] = {{3, 7}, {8, 11}, {12, 15}, {16, 23}, {24, 1000000}};
  std::vector<experiments::PlotSeries> vs_stars;
  for (std::size_t mi = 0; mi < M; ++mi) {
    experiments::PlotSeries ser;
    ser.label = names[mi];
    ser.style = experiments::PlotSeries::Style::Line;
    ser.color = kColours[mi % 7];
    for (const auto& bn : bins) {
      Pooled p;
      for (const auto& r : res)
        if (!r.solves.empty() && r.solves[mi][main].ok && r.solves[mi][main].stars >= bn[0] &&
            r.solves[mi][main].stars <= bn[1])
          p.add(r.solves[mi][main]);
      by_stars.add_row({names[mi], std::int64_t(bn[0]), std::int64_t(bn[1]), std::int64_t(p.z.size()), mean(p.n),
                        rms(p.c), rms(p.z), p.cross_noise(), stdev(p.z)});
      if (p.z.size() >= 2) {
        ser.x.push_back(mean(p.n));
        ser.y.push_back(p.cross_noise());
      }
    }
    vs_stars.push_back(ser);
  }
  return {std::move(by_stars), std::move(vs_stars)};
}

// By magnitude limit.
Breakdown by_limit_table(const std::vector<FrameResult>& res, const Models& models, const std::vector<double>& limits) {
  using io::ColumnType;
  const auto& names = models.names;
  const std::size_t M = names.size(), L = limits.size();
  io::Table by_limit("by_mag_limit", {{"model", "", ColumnType::Text},
                                      {"mag_limit", "mag", ColumnType::Real},
                                      {"frames_solved", "", ColumnType::Integer},
                                      {"mean_stars", "", ColumnType::Real},
                                      {"cross_rms_arcsec", "arcsec", ColumnType::Real},
                                      {"roll_rms_arcsec", "arcsec", ColumnType::Real},
                                      {"cross_noise_arcsec", "arcsec", ColumnType::Real},
                                      {"roll_noise_arcsec", "arcsec", ColumnType::Real}});
  std::vector<experiments::PlotSeries> vs_limit;
  for (std::size_t mi = 0; mi < M; ++mi) {
    experiments::PlotSeries ser;
    ser.label = names[mi];
    ser.style = experiments::PlotSeries::Style::Line;
    ser.color = kColours[mi % 7];
    for (std::size_t li = 0; li < L; ++li) {
      Pooled p;
      for (const auto& r : res)
        if (!r.solves.empty() && r.solves[mi][li].ok) p.add(r.solves[mi][li]);
      by_limit.add_row({names[mi], limits[li], std::int64_t(p.z.size()), mean(p.n), rms(p.c), rms(p.z),
                        p.cross_noise(), stdev(p.z)});
      ser.x.push_back(limits[li]);
      ser.y.push_back(p.cross_noise());
    }
    vs_limit.push_back(ser);
  }
  return {std::move(by_limit), std::move(vs_limit)};
}

// Distribution of the cross-boresight error per model about its bias (histogram, 40 bins).
std::vector<experiments::PlotSeries> error_histogram(const std::vector<FrameResult>& res, const Models& models,
                                                     const io::Table& summary, std::size_t main) {
  const auto& names = models.names;
  const std::size_t M = names.size();
  std::vector<std::array<double, 2>> bias(M);
  for (std::size_t mi = 0; mi < M; ++mi) bias[mi] = {summary.real(3 * mi, 3), summary.real(3 * mi + 1, 3)};
  std::vector<experiments::PlotSeries> hist;
  double top = 0;
  for (std::size_t mi = 0; mi < M; ++mi) top = std::max(top, 3 * std::hypot(summary.real(3 * mi, 4), summary.real(3 * mi + 1, 4)));
  if (!(top > 0)) top = 1;
  const int nb = 40;
  for (std::size_t mi = 0; mi < M; ++mi) {
    experiments::PlotSeries ser;
    ser.label = names[mi];
    ser.style = experiments::PlotSeries::Style::Line;
    ser.color = kColours[mi % 7];
    std::vector<double> count(nb, 0.0);
    int total = 0;
    for (const auto& r : res) {
      if (r.solves.empty() || !r.solves[mi][main].ok) continue;
      const double e = std::hypot(r.solves[mi][main].err[0] - bias[mi][0], r.solves[mi][main].err[1] - bias[mi][1]);
      ++total;
      const int b = int(e / top * nb);
      if (b < nb) count[std::size_t(b)] += 1;
    }
    for (int b = 0; b < nb; ++b) {
      ser.x.push_back((b + 0.5) * top / nb);
      ser.y.push_back(total ? count[std::size_t(b)] / total : 0.0);
    }
    hist.push_back(ser);
  }
  return hist;
}

// The report and every file of the run folder; returns the terminal summary.
std::string write_outputs(const AttitudeMcScenario& s, const Models& models, const std::vector<FrameResult>& res,
                          io::OutputDir& out, std::size_t main, double f_px, int W) {
  const auto& names = models.names;
  const auto& sets = models.sets;
  const auto& notes = models.notes;
  const std::size_t M = names.size(), L = s.mc.mag_limits.size(), field_index = models.field_index;
  const int frames = int(res.size());
  int identified = 0, frames_false = 0, false_ids = 0, matched = 0;
  for (const auto& r : res) {
    identified += r.identified;
    frames_false += r.false_ids > 0;
    false_ids += r.false_ids;
    matched += r.matched;
  }
  const io::Table per_frame = per_frame_table(res, models, main);
  const io::Table summary = summary_table(res, models, main, f_px, W);
  const auto [by_stars, vs_stars] = by_stars_table(res, models, main);
  const auto [by_limit, vs_limit] = by_limit_table(res, models, s.mc.mag_limits);
  const std::vector<experiments::PlotSeries> hist = error_histogram(res, models, summary, main);
  out.write_table("attitudes.csv", per_frame);
  out.write_table("summary.csv", summary);
  out.write_table("by_stars.csv", by_stars);
  out.write_table("by_mag_limit.csv", by_limit);
  io::write_text_atomic(out.path("scenario.toml"), s.text);
  for (std::size_t mi = 1; mi < M; ++mi)
    if (mi != field_index)
      analysis::save_json_file(out.path("models/correction_" + names[mi] + ".json").string(),
                               analysis::to_json(sets[mi]));
  auto plot = [&](const std::string& file, experiments::PlotSpec spec) {
    const std::string svg = experiments::render_svg(spec);
    io::write_text_atomic(out.path("plots/" + file + ".svg"), svg);
    io::write_bytes_atomic(out.path("plots/" + file + ".png"), io::svg_to_png(svg));
  };
  {
    experiments::PlotSpec p;
    p.title = "Cross-boresight attitude error about its bias, " + std::to_string(identified) + " attitudes";
    p.x_label = "|cross-boresight error - bias| (arcsec)";
    p.y_label = "fraction of frames";
    p.series = hist;
    plot("error_distribution", p);
  }
  {
    experiments::PlotSpec p;
    p.title = "Cross-boresight noise (per axis, bias removed) against the stars used";
    p.x_label = "stars used";
    p.y_label = "noise (arcsec)";
    p.series = vs_stars;
    plot("error_vs_stars", p);
  }
  if (L > 1) {
    experiments::PlotSpec p;
    p.title = "Cross-boresight noise (per axis, bias removed) against the magnitude limit";
    p.x_label = "magnitude limit (V)";
    p.y_label = "noise (arcsec)";
    p.series = vs_limit;
    plot("error_vs_mag_limit", p);
  }

  std::ostringstream o;
  o << "attitude Monte Carlo: " << frames << " random attitudes, " << identified << " identified ("
    << fmt(100.0 * identified / frames, 1) << "%), " << frames_false << " with a false identification ("
    << false_ids << " of " << matched << " matched stars)\n";
  o << "model        axis  bias   noise  RMS    covariance  Liebe  weighted  (arcsec; centroid sigma px)\n";
  for (std::size_t r = 0; r < summary.rows(); ++r) {
    char line[200];
    std::snprintf(line, sizeof line, "%-12s %-4s %6s %6s %6s %10s %6s %9s   %s\n", summary.text(r, 0).c_str(),
                  summary.text(r, 1).c_str(), fmt(summary.real(r, 3)).c_str(), fmt(summary.real(r, 4)).c_str(),
                  fmt(summary.real(r, 5)).c_str(), fmt(summary.real(r, 6)).c_str(), fmt(summary.real(r, 8)).c_str(),
                  fmt(summary.real(r, 9)).c_str(), fmt(summary.real(r, 7), 4).c_str());
    o << line;
  }
  for (const auto& n : notes) o << "note: " << n << "\n";
  std::ostringstream md;
  md << "# Attitude Monte Carlo\n\nSensor: " << s.calibration.base.sensor.summary() << ".\n\n```\n" << o.str()
     << "```\n\n"
     << "Errors are rotation vectors of the estimated camera frame from the true one (x, y cross-boresight, z roll), "
        "from the stars brighter than V " << fmt(s.mc.mag_limits[main], 1)
     << ". Bias: mean over the frames; noise: standard deviation; covariance: the RMS of the uncorrected solution's "
        "1-sigma (Shuster's, from the centroids' reported noise); Liebe: Liebe 2002's prediction of the noise from "
        "the centroid errors' standard deviation against truth (along y for the x axis, along x for the y axis), "
        "the focal length and each frame's star count; weighted: the same with the solution's weights and each "
        "star's own centroid spread (per half magnitude) and lever arm.\n\n"
        "Files: attitudes.csv (per frame), summary.csv, by_stars.csv, by_mag_limit.csv, plots/, models/.\n";
  // The noise against the star count and the magnitude limit, and the plots.
  auto md_table = [&](const io::Table& t, const std::vector<std::size_t>& cols, const std::string& title) {
    md << "\n## " << title << "\n\n|";
    for (std::size_t c : cols) md << " " << t.columns()[c].name << " |";
    md << "\n|";
    for (std::size_t i = 0; i < cols.size(); ++i) md << "---|";
    md << "\n";
    for (std::size_t r = 0; r < t.rows(); ++r) {
      md << "|";
      for (std::size_t c : cols) {
        const auto type = t.columns()[c].type;
        md << " "
           << (type == io::ColumnType::Text      ? t.text(r, c)
               : type == io::ColumnType::Integer ? std::to_string(t.integer(r, c))
                                                 : fmt(t.real(r, c)))
           << " |";
      }
      md << "\n";
    }
  };
  md_table(by_stars, {0, 1, 2, 3, 4, 7, 8}, "Noise against the stars used (arcsec)");
  md_table(by_limit, {0, 1, 2, 3, 6, 7}, "Noise against the magnitude limit (arcsec)");
  md << "\n## Plots\n\n![error distribution](plots/error_distribution.png)\n"
     << "![noise against the stars used](plots/error_vs_stars.png)\n";
  if (L > 1) md << "![noise against the magnitude limit](plots/error_vs_mag_limit.png)\n";
  io::write_text_atomic(out.path("report.md"), md.str());
  return o.str();
}


}  // namespace

std::string run_attitude_mc(const AttitudeMcScenario& s, const AttitudeMcOptions& opt) {
  if (opt.out_dir.empty()) throw InputError("attitude: --out FOLDER is required");
  const int frames = s.mc.attitudes;
  const std::uint64_t seed = s.calibration.base.seed;
  scene::check_frame_memory(s.map.base);
  experiments::MicrostepScenario cal = s.calibration;
  cal.base.seed = seed;
  const Models models = fit_models(s, cal, opt.monitor);

  const starmap::Starmap map(s.map);
  io::OutputDir out(opt.out_dir, {opt.force, "attitude"});
  const FrameSolver solver(s, cal, map, models, seed);
  std::vector<FrameResult> res(static_cast<std::size_t>(frames));
  std::atomic<std::uint64_t> done{0};
  opt.monitor.progress("attitudes", 0, std::uint64_t(frames));
  starsim::parallel_for(0, frames, [&](int k) {
    res[std::size_t(k)] = solver.solve(k);
    opt.monitor.progress("attitudes", done.fetch_add(1) + 1, std::uint64_t(frames));
  });
  opt.monitor.progress("attitudes", std::uint64_t(frames), std::uint64_t(frames));
  const std::string summary =
      write_outputs(s, models, res, out, s.mc.mag_limits.size() - 1, solver.focal_length_px(), solver.width_px());
  out.commit();
  return summary;
}

}  // namespace starsim::attitude
