// The calibration's objective, optimiser and curvature analysis (calibrate.h).
#include "starsim/calibrate/calibrate.h"

#include <Eigen/Dense>
#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <map>

#include "calibrate_detail.h"
#include "starsim/core/error.h"
#include "starsim/core/parallel.h"
#include "starsim/core/rng.h"
#include "starsim/experiments/microstep_study.h"
#include "starsim/scene/scenario.h"
#include "starsim/study/sweep_run.h"

namespace starsim::calibrate {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The objective where the scenario cannot be measured: far above any fit.
constexpr double kFailed = 1e12;

std::vector<scene::Override> overrides_at(const CalibrationSpec& spec, const std::vector<double>& theta) {
  std::vector<scene::Override> ov = spec.overrides;
  for (std::size_t p = 0; p < spec.parameters.size(); ++p) ov.push_back({spec.parameters[p].key, detail::literal(theta[p])});
  return ov;
}

// The scenario at theta, reduced to the runs and methods the targets need.
experiments::MicrostepScenario scenario_at(const CalibrationSpec& spec, const std::vector<double>& theta) {
  experiments::MicrostepScenario s =
      experiments::parse_microstep_scenario(spec.base_text, spec.base_file, spec.base_dir, overrides_at(spec, theta));
  std::vector<experiments::RunSpec> kept;
  for (const auto& r : s.runs)
    if (std::find(spec.runs.begin(), spec.runs.end(), r.name) != spec.runs.end()) kept.push_back(r);
  s.runs = std::move(kept);
  // Only the methods the targets name, and the references of their axes.
  std::vector<std::string> methods;
  bool any_x = false, any_y = false;
  for (const auto& g : spec.targets) {
    if (g.curve || g.method == "none") continue;
    (g.axis == "x" ? any_x : any_y) = true;
    if (std::find(methods.begin(), methods.end(), g.method) == methods.end()) methods.push_back(g.method);
  }
  if (!any_x) s.compensation.reference_x.clear();
  if (!any_y) s.compensation.reference_y.clear();
  s.compensation.methods = methods;
  if (std::find(methods.begin(), methods.end(), "model") == methods.end()) {
    s.compensation.model_file.clear();
    s.compensation.model_x = s.compensation.model_y = nullptr;
  }
  return s;
}

// One column of a task table's row for (run, axis, method).
double metric_of(const io::Table& t, const std::string& run, const std::string& axis, const std::string& method,
                 const std::string& metric) {
  std::size_t col = t.columns().size();
  for (std::size_t c = 0; c < t.columns().size(); ++c)
    if (t.columns()[c].name == metric) col = c;
  if (col == t.columns().size()) return kNaN;
  for (std::size_t i = 0; i < t.rows(); ++i) {
    const auto& r = t.row(i);
    if (std::get<std::string>(r[0]) == run && std::get<std::string>(r[1]) == axis &&
        std::get<std::string>(r[2]) == method)
      return std::get<double>(r[col]);
  }
  return kNaN;
}

// The model's terms of one replicate.
std::vector<double> replicate_terms(const CalibrationSpec& spec, const experiments::MicrostepScenario& s,
                                    const Monitor& heartbeat) {
  const experiments::MicrostepResults r = experiments::compute_microstep(s, heartbeat);
  const io::Table t = study::task_metrics(s, r);
  std::vector<double> out;
  for (const auto& g : spec.targets) {
    if (g.curve) {
      const analysis::AxisSeries* a = r.find(g.run)->axis(detail::axis_of(g.axis));
      std::vector<double> m, se, n;
      detail::bin_curve(*a, g.bins, m, se, n);
      out.insert(out.end(), m.begin(), m.end());
    } else if (g.metric == "improvement_pct") {
      const double before = metric_of(t, g.run, g.axis, "none", "std_dx");
      const double after = metric_of(t, g.run, g.axis, g.method, "std_dx");
      out.push_back(100.0 * (1.0 - after / before));
    } else {
      out.push_back(metric_of(t, g.run, g.axis, g.method, g.metric));
    }
  }
  return out;
}

}  // namespace

std::string scenario_text_at(const CalibrationSpec& spec, const std::vector<double>& theta) {
  toml::table doc = scene::parse_toml(spec.base_text, spec.base_file);
  scene::apply_overrides(doc, overrides_at(spec, theta));
  return scene::to_toml_text(doc);
}

Evaluation evaluate(const CalibrationSpec& spec, const std::vector<double>& theta, const Monitor& heartbeat) {
  Evaluation ev;
  ev.theta = theta;
  std::size_t terms = 0;
  for (const auto& g : spec.targets) terms += g.terms();
  experiments::MicrostepScenario s;
  try {
    s = scenario_at(spec, theta);
  } catch (const InputError& e) {
    ev.failure = e.what();
  }
  const int R = spec.replicates;
  std::vector<std::vector<double>> reps(R);
  std::vector<std::string> errors(R);
  if (ev.failure.empty()) {
    const std::uint64_t seed = s.base.seed;
    starsim::parallel_for(0, R, [&](int r) {
      experiments::MicrostepScenario sr = s;
      sr.base.seed = r == 0 ? seed : derive_seed(seed, "replicate=" + std::to_string(r));
      try {
        reps[r] = replicate_terms(spec, sr, heartbeat);
      } catch (const InputError& e) {
        errors[r] = e.what();
      }
    });
    for (const auto& e : errors)
      if (!e.empty() && ev.failure.empty()) ev.failure = e;
  }
  ev.model.assign(terms, kNaN);
  ev.model_se.assign(terms, kNaN);
  if (ev.failure.empty())
    for (std::size_t k = 0; k < terms; ++k) {
      double sum = 0, sum2 = 0;
      int n = 0;
      for (int r = 0; r < R; ++r)
        if (std::isfinite(reps[r][k])) sum += reps[r][k], sum2 += reps[r][k] * reps[r][k], ++n;
      if (!n) continue;
      ev.model[k] = sum / n;
      if (n > 1) ev.model_se[k] = std::sqrt(std::max(0.0, (sum2 - n * ev.model[k] * ev.model[k]) / (n - 1)) / n);
    }
  // Residuals: figures, then curve bins (a bin the measurement leaves out
  // counts 0; one the model leaves empty compares the measured mean with 0),
  // then the priors.
  std::size_t k = 0;
  for (const auto& g : spec.targets) {
    const double w = std::sqrt(g.weight);
    if (!g.curve) {
      ev.residual.push_back(ev.failure.empty() && std::isfinite(ev.model[k]) ? w * (ev.model[k] - g.value) / g.sigma
                                                                            : kNaN);
      ++k;
      continue;
    }
    for (int b = 0; b < g.bins; ++b, ++k) {
      if (!std::isfinite(g.curve_sigma[b])) {
        ev.residual.push_back(0.0);
        continue;
      }
      // The measured bin's error and the model's (its replicates sample
      // other UX in the bin), in quadrature.
      const double m = std::isfinite(ev.model[k]) ? ev.model[k] : 0.0;
      const double se = std::isfinite(ev.model_se[k]) ? ev.model_se[k] : 0.0;
      const double sig = std::sqrt(g.curve_sigma[b] * g.curve_sigma[b] + se * se);
      ev.residual.push_back(ev.failure.empty() ? w * (m - g.curve_value[b]) / sig : kNaN);
    }
  }
  for (std::size_t p = 0; p < spec.parameters.size(); ++p) {
    const auto& q = spec.parameters[p];
    if (q.prior_mean) ev.residual.push_back((theta[p] - *q.prior_mean) / *q.prior_sigma);
  }
  ev.objective = 0;
  for (double r : ev.residual) ev.objective += std::isfinite(r) ? r * r : kFailed;
  if (!ev.failure.empty()) ev.objective = std::max(ev.objective, kFailed);
  return ev;
}

namespace {

struct Context {
  const CalibrationSpec* spec = nullptr;
  const Monitor* monitor = nullptr;
  std::string phase;
  std::map<std::vector<double>, Evaluation> cache;  // by u
  CalibrationResult* result = nullptr;
  double best = std::numeric_limits<double>::infinity();
  std::vector<double> best_u;
  std::uint64_t budget = 0;
  // NLopt turns any exception of the objective into "nlopt failure": the
  // objective keeps it here and stops NLopt (forced_stop); run_phase rethrows
  // it, so Ctrl-C in Python is a KeyboardInterrupt and a full disk an OutputError.
  std::exception_ptr failure;

  std::vector<double> theta(const std::vector<double>& u) const {
    std::vector<double> t(u.size());
    for (std::size_t p = 0; p < u.size(); ++p) {
      const auto& q = spec->parameters[p];
      t[p] = q.min + std::clamp(u[p], 0.0, 1.0) * (q.max - q.min);
    }
    return t;
  }
  const Evaluation& at(const std::vector<double>& u) {
    auto it = cache.find(u);
    if (it == cache.end()) {
      // Inside an evaluation the micro-step runs report their positions as
      // this evaluation still running: a front end answers Ctrl-C within one
      // turntable position, not one evaluation.
      Monitor heartbeat;
      const std::uint64_t n = result->evaluations, total = std::max<std::uint64_t>(budget, n + 1);
      heartbeat.on_progress = [m = monitor, n, total](std::string_view, std::uint64_t, std::uint64_t) {
        m->progress("evaluations", n, total);
      };
      it = cache.emplace(u, evaluate(*spec, theta(u), heartbeat)).first;
      ++result->evaluations;
      const double f = it->second.objective;
      // The best point is the optimiser's: the curvature and the slices
      // only probe around it (a slice point below it is reported instead).
      if (f < best && (phase == "global" || phase == "local")) best = f, best_u = u;
      result->progress.push_back({result->evaluations, phase, it->second.theta, f, best});
      monitor->progress("evaluations", std::uint64_t(result->evaluations), std::max<std::uint64_t>(budget, result->evaluations));
    }
    return it->second;
  }
};

double objective(const std::vector<double>& u, std::vector<double>& grad, void* data) {
  (void)grad;  // derivative-free methods only
  Context& ctx = *static_cast<Context*>(data);
  try {
    return ctx.at(u).objective;
  } catch (...) {
    ctx.failure = std::current_exception();
    throw nlopt::forced_stop();
  }
}

nlopt::algorithm global_algorithm(const std::string& n) {
  if (n == "crs2") return nlopt::GN_CRS2_LM;
  if (n == "isres") return nlopt::GN_ISRES;
  return nlopt::GN_DIRECT_L;
}
nlopt::algorithm local_algorithm(const std::string& n) {
  if (n == "neldermead") return nlopt::LN_NELDERMEAD;
  if (n == "sbplx") return nlopt::LN_SBPLX;
  if (n == "cobyla") return nlopt::LN_COBYLA;
  return nlopt::LN_BOBYQA;
}

void run_phase(nlopt::opt& opt, Context& ctx, std::vector<double> u) {
  const std::size_t P = u.size();
  opt.set_lower_bounds(std::vector<double>(P, 0.0));
  opt.set_upper_bounds(std::vector<double>(P, 1.0));
  opt.set_min_objective(objective, &ctx);
  double f = 0;
  try {
    opt.optimize(u, f);
  } catch (const nlopt::forced_stop&) {
    if (ctx.failure) std::rethrow_exception(ctx.failure);
    throw std::logic_error("calibrate: NLopt stopped without a reason");
  } catch (const nlopt::roundoff_limited&) {
    // the best point so far stands
  } catch (const std::invalid_argument& e) {
    throw std::logic_error(std::string("calibrate: NLopt refused its arguments: ") + e.what());
  } catch (const std::runtime_error&) {
    if (ctx.failure) std::rethrow_exception(ctx.failure);  // NLopt's own wrapping of it
    throw;
  }
}

}  // namespace

CalibrationResult run_calibration(const CalibrationSpec& spec, const Monitor& monitor) {
  CalibrationResult res;
  const std::size_t P = spec.parameters.size();
  Context ctx;
  ctx.spec = &spec;
  ctx.monitor = &monitor;
  ctx.phase = "global";
  ctx.result = &res;
  const auto& op = spec.optimizer;
  ctx.budget = std::uint64_t(op.global == "none" ? 0 : op.global_evaluations) +
               std::uint64_t(op.local == "none" ? 0 : op.local_evaluations) + 2 * P + 1 +
               P * std::uint64_t(op.profile_points);
  std::vector<double> u0(P);
  for (std::size_t p = 0; p < P; ++p) {
    const auto& q = spec.parameters[p];
    u0[p] = (q.start - q.min) / (q.max - q.min);
  }
  if (op.global != "none") {
    nlopt::srand(op.seed);
    nlopt::opt g(global_algorithm(op.global), unsigned(P));
    g.set_maxeval(op.global_evaluations);
    run_phase(g, ctx, u0);
    u0 = ctx.best_u;
  }
  if (op.local != "none") {
    ctx.phase = "local";
    nlopt::opt l(local_algorithm(op.local), unsigned(P));
    l.set_maxeval(op.local_evaluations);
    l.set_xtol_rel(op.xtol_rel);
    std::vector<double> step(P);
    for (std::size_t p = 0; p < P; ++p) step[p] = std::min(0.1, std::max(0.02, 0.5 * std::min(u0[p], 1.0 - u0[p])));
    l.set_initial_step(step);
    run_phase(l, ctx, u0);
  }
  const std::vector<double> ub = ctx.best_u.empty() ? u0 : ctx.best_u;
  res.best = ctx.at(ub);

  // Curvature: the residuals' Jacobian in u by central differences (one-sided at a bound).
  ctx.phase = "curvature";
  const std::size_t M = res.best.residual.size();
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(Eigen::Index(M), Eigen::Index(P));
  const double h = op.curvature_step;
  bool finite = res.best.failure.empty();
  for (std::size_t p = 0; p < P && finite; ++p) {
    std::vector<double> lo = ub, hi = ub;
    lo[p] = std::max(0.0, ub[p] - h);
    hi[p] = std::min(1.0, ub[p] + h);
    const Evaluation& a = ctx.at(lo);
    const Evaluation& b = ctx.at(hi);
    for (std::size_t i = 0; i < M; ++i) {
      const double d = (b.residual[i] - a.residual[i]) / (hi[p] - lo[p]);
      finite = finite && std::isfinite(d);
      J(Eigen::Index(i), Eigen::Index(p)) = d;
    }
  }
  res.parameters.resize(P);
  res.correlation.assign(P, std::vector<double>(P, kNaN));
  for (std::size_t p = 0; p < P; ++p) {
    res.parameters[p].best = res.best.theta[p];
    res.parameters[p].sigma = kNaN;
    res.parameters[p].status = "unknown";
  }
  // Slices: chi^2 across each parameter's range, the others at the best point.
  if (op.profile_points >= 2) {
    ctx.phase = "profile";
    const double f0 = res.best.objective;
    for (std::size_t p = 0; p < P; ++p) {
      const auto& q = spec.parameters[p];
      std::vector<std::pair<double, double>> pts;  // (u, chi^2), sorted by u
      for (int k = 0; k < op.profile_points; ++k) {
        std::vector<double> u = ub;
        u[p] = double(k) / double(op.profile_points - 1);
        pts.push_back({u[p], ctx.at(u).objective});
      }
      pts.push_back({ub[p], f0});
      std::sort(pts.begin(), pts.end());
      const auto it = std::find(pts.begin(), pts.end(), std::pair<double, double>{ub[p], f0});
      const std::size_t b = std::size_t(it - pts.begin());
      double lo = 0.0, hi = 1.0;
      for (std::size_t k = b; k > 0; --k)
        if (pts[k - 1].second - f0 > 1.0) {
          const double t = (f0 + 1.0 - pts[k].second) / (pts[k - 1].second - pts[k].second);
          lo = pts[k].first + std::clamp(t, 0.0, 1.0) * (pts[k - 1].first - pts[k].first);
          break;
        }
      for (std::size_t k = b; k + 1 < pts.size(); ++k)
        if (pts[k + 1].second - f0 > 1.0) {
          const double t = (f0 + 1.0 - pts[k].second) / (pts[k + 1].second - pts[k].second);
          hi = pts[k].first + std::clamp(t, 0.0, 1.0) * (pts[k + 1].first - pts[k].first);
          break;
        }
      auto& pr = res.parameters[p];
      for (const auto& [u, f] : pts) pr.profile.push_back({q.min + u * (q.max - q.min), f});
      pr.profile_lo = q.min + lo * (q.max - q.min);
      pr.profile_hi = q.min + hi * (q.max - q.min);
    }
  }
  if (!finite) return res;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  const Eigen::MatrixXd V = svd.matrixV();
  for (Eigen::Index k = 0; k < Eigen::Index(P); ++k) {
    res.singular_values.push_back(k < sv.size() ? sv(k) : 0.0);
    std::vector<double> v(P);
    for (std::size_t p = 0; p < P; ++p) v[p] = V(Eigen::Index(p), k);
    // Sign convention: the largest component positive (reproducible output).
    const auto big = std::max_element(v.begin(), v.end(), [](double a, double b) { return std::abs(a) < std::abs(b); });
    if (*big < 0)
      for (double& x : v) x = -x;
    res.singular_vectors.push_back(v);
  }
  // Gauss-Newton covariance in u: V diag(1/s^2) V^T; a direction with s below
  // 1e-9 of the largest is infinitely uncertain.
  const double smax = res.singular_values.empty() ? 0.0 : res.singular_values.front();
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(Eigen::Index(P), Eigen::Index(P));
  std::vector<bool> flat(P, false);
  for (std::size_t k = 0; k < P; ++k) {
    const double s = res.singular_values[k];
    if (!(s > 1e-9 * smax) || s == 0) {
      for (std::size_t p = 0; p < P; ++p)
        if (std::abs(res.singular_vectors[k][p]) > 0.1) flat[p] = true;
      continue;
    }
    const Eigen::VectorXd v = V.col(Eigen::Index(k));
    C += v * v.transpose() / (s * s);
  }
  for (std::size_t p = 0; p < P; ++p) {
    const auto& q = spec.parameters[p];
    const double su = flat[p] ? std::numeric_limits<double>::infinity() : std::sqrt(C(Eigen::Index(p), Eigen::Index(p)));
    auto& pr = res.parameters[p];
    pr.sigma = su * (q.max - q.min);
    const bool bound = ub[p] < 1e-3 || ub[p] > 1.0 - 1e-3;
    pr.status = su > 0.5 ? "degenerate" : bound ? "at bound" : su > 0.1 ? "weak" : "determined";
    for (std::size_t r = 0; r < P; ++r)
      if (!flat[p] && !flat[r])
        res.correlation[p][r] = C(Eigen::Index(p), Eigen::Index(r)) /
                                std::sqrt(C(Eigen::Index(p), Eigen::Index(p)) * C(Eigen::Index(r), Eigen::Index(r)));
  }
  return res;
}

}  // namespace starsim::calibrate
