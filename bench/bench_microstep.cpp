// bench_microstep: the micro-step experiment (issue 3, "Benchmark") timed
// side by side with a plain reference implementation written here. Not a
// test: it prints timings, targets (PASS/MISS), the ratio and a sanity line,
// and always exits 0.
//
//   (1) one micro-step run end to end: 95 positions x 15 frames of a 32 x 32
//       window (render, centroid, analyse, fit the seed's order-7 polynomial,
//       evaluate std(DX) before/after). Target: median <= 20 ms.
//   (2) the whole Table 1 reproduction of the embedded paper scenario
//       (scenarios/paper/hu2017.toml: every run measured, every model fitted
//       and evaluated). Target: median <= 1 s. Also timed once with all the
//       report files written.
//
// Both use the paper scenario's physics (its [psf], [detector], [microstep],
// [centroid]); the reference renders its run (1) at the same true positions.
// The reference is what a straightforward program does: per-pixel std::erf
// differences for the expected electrons (fill factor included), std::mt19937_64
// with std::poisson_distribution / std::normal_distribution for PRNU, DSNU,
// shot and read noise, rounding and clipping to 8 bits, a plain thresholded
// centre of gravity, and an Eigen Householder-QR polynomial fit; one thread.
// starsim runs on all cores (TBB) unless --threads is given.
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "starsim/analysis/compensation_metrics.h"
#include "starsim/analysis/compensation_series.h"
#include "starsim/experiments/microstep_report.h"
#include "starsim/experiments/microstep_run.h"
#include "starsim/optics/camera.h"

namespace {

using namespace starsim;
using namespace starsim::experiments;

double seconds_of(const std::function<void()>& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double median_seconds(int reps, const std::function<void()>& f) {
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) t.push_back(seconds_of(f));
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// starsim: one run end to end; returns std(DX) before and after the polynomial.
std::pair<double, double> starsim_run(const MicrostepScenario& s, const RunSpec& run) {
  const MeasuredRun m = simulate_run(s, run);
  const analysis::AxisSeries series = analysis::analyse(m.axis_run(analysis::Axis::X));
  analysis::SeriesFitParams p;
  p.order = s.compensation.order;
  const auto model = analysis::fit_step_model(series, p);
  const analysis::RunMetrics r = analysis::evaluate(*model, series);
  return {r.step.std_before, r.step.std_after};
}

// ---- the plain reference --------------------------------------------------------

double stddev(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x;
  m /= double(v.size());
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / double(v.size() - 1));
}

std::pair<double, double> reference_run(const MicrostepScenario& s, const std::vector<double>& xs,
                                        const std::vector<double>& ys, const Window& win) {
  const auto& d = s.base.detector;
  const double sigma = s.base.psf.gaussian.sigma_x_px, N = s.microstep.electrons, t = s.base.exposure_s;
  const auto ap = d.response.aperture();
  const double max_dn = double((1 << d.adc.adc_bits) - 1), M = s.centroid.threshold_dn;
  const int W = win.width, H = win.height;
  std::mt19937_64 rng(s.base.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  // Fixed patterns, once per run.
  std::vector<double> gain(std::size_t(W * H)), dark(std::size_t(W * H));
  for (std::size_t i = 0; i < gain.size(); ++i) {
    gain[i] = std::max(0.0, 1.0 + d.response.prnu_rms * normal(rng));
    dark[i] = std::max(0.0, d.dark.dark_current_e_per_s + d.dark.dsnu_e_per_s * normal(rng));
  }
  const double k = 1.0 / (std::sqrt(2.0) * sigma);
  std::vector<double> expected(gain.size()), mean_x(xs.size());
  for (std::size_t p = 0; p < xs.size(); ++p) {
    for (int j = 0; j < H; ++j)
      for (int i = 0; i < W; ++i) {
        const double X = win.x0 + i, Y = win.y0 + j;
        const double fx = 0.5 * (std::erf((X + ap.x_hi - xs[p]) * k) - std::erf((X + ap.x_lo - xs[p]) * k));
        const double fy = 0.5 * (std::erf((Y + ap.y_hi - ys[p]) * k) - std::erf((Y + ap.y_lo - ys[p]) * k));
        expected[std::size_t(j * W + i)] = N * fx * fy;
      }
    double sum_x = 0;
    for (int f = 0; f < s.microstep.frames_per_position; ++f) {
      double sh = 0, shx = 0;
      for (int j = 0; j < H; ++j)
        for (int i = 0; i < W; ++i) {
          const std::size_t q = std::size_t(j * W + i);
          const double mu = (expected[q] + d.noise.background_e_per_px_s * t) * gain[q] + dark[q] * t;
          double e = double(std::poisson_distribution<long>(mu)(rng));
          e = std::min(e, d.full_well.full_well_e) + d.noise.read_noise_e * normal(rng);
          const double dn = std::clamp(std::floor(d.adc.bias_dn + e / d.adc.gain_e_per_dn + 0.5), 0.0, max_dn);
          if (dn >= M) {  // Eq. 1-2 of Hu 2017
            sh += dn - M;
            shx += (dn - M) * (win.x0 + i);
          }
        }
      sum_x += shx / sh;
    }
    mean_x[p] = sum_x / s.microstep.frames_per_position;
  }
  // Eq. 6-8, then the order-7 polynomial of t = 2 UX - 1 by Householder QR.
  const std::size_t n = xs.size() - 1;
  std::vector<double> DX(n);
  double mean = 0;
  for (std::size_t i = 0; i < n; ++i) mean += DX[i] = mean_x[i + 1] - mean_x[i];
  mean /= double(n);
  for (double& v : DX) v -= mean;
  const int order = s.compensation.order;
  Eigen::MatrixXd A(n, order + 1);
  Eigen::VectorXd b(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double u = mean_x[i] - std::floor(mean_x[i]), tt = 2 * u - 1;
    double pw = 1;
    for (int c = 0; c <= order; ++c, pw *= tt) A(Eigen::Index(i), c) = pw;
    b(Eigen::Index(i)) = DX[i];
  }
  const Eigen::VectorXd coef = A.householderQr().solve(b);
  const Eigen::VectorXd res = A * coef - b;
  return {stddev(DX), stddev(std::vector<double>(res.data(), res.data() + res.size()))};
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 0;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::string(argv[i]) == "--threads") threads = std::atoi(argv[i + 1]);
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  try {
    const MicrostepScenario s = default_microstep_scenario();
    const RunSpec& run = s.run(s.compensation.reference_x);
    std::printf("bench_microstep: paper scenario, run '%s': %d positions x %d frames of %d x %d px; %d threads\n",
                run.name.c_str(), s.microstep.positions, s.microstep.frames_per_position, s.microstep.window_px,
                s.microstep.window_px, threads > 0 ? threads : tbb::info::default_concurrency());

    // (1) one run.
    std::pair<double, double> ours{};
    starsim_run(s, run);  // warm-up
    const double t_ours = median_seconds(21, [&] { ours = starsim_run(s, run); });
    const auto traj = trajectory(s, run);
    const Window win = run_window(s, traj);
    const optics::Camera cam = s.base.camera_model();
    std::vector<double> xs, ys;
    for (const auto& p : traj) {
      const auto q = cam.project(p.actual_x_deg, p.actual_y_deg);
      xs.push_back(q.x_px);
      ys.push_back(q.y_px);
    }
    std::pair<double, double> ref{};
    const double t_ref = median_seconds(3, [&] { ref = reference_run(s, xs, ys, win); });
    std::printf("\n(1) one micro-step run end to end (render, centroid, fit, evaluate), median\n");
    std::printf("    starsim    %8.2f ms   target <= 20 ms: %s\n", 1e3 * t_ours, t_ours <= 0.020 ? "PASS" : "MISS");
    std::printf("    reference  %8.2f ms   (std::erf, mt19937_64, plain CoG, Eigen QR; 1 thread)\n", 1e3 * t_ref);
    std::printf("    ratio      %8.1f x faster than the reference\n", t_ref / t_ours);
    std::printf("    sanity: std(DX) before/after the polynomial: starsim %.4f / %.4f px, reference %.4f / %.4f px "
                "(different random streams; same physics)\n",
                ours.first, ours.second, ref.first, ref.second);

    // (2) the whole Table 1 reproduction.
    MicrostepResults res;
    const double t_table = median_seconds(5, [&] { res = compute_microstep(s); });
    const auto out = std::filesystem::temp_directory_path() / "starsim_bench_microstep";
    std::filesystem::remove_all(out);
    const double t_files = seconds_of([&] { run_microstep(s, out.string()); });
    std::filesystem::remove_all(out);
    const double t_ref_table = t_ref * double(s.runs.size());
    std::printf("\n(2) whole Table 1 reproduction (%zu runs: measure, fit, evaluate), median\n", s.runs.size());
    std::printf("    starsim    %8.1f ms   target <= 1 s: %s   (with all report files and plots: %.1f ms)\n",
                1e3 * t_table, t_table <= 1.0 ? "PASS" : "MISS", 1e3 * t_files);
    std::printf("    reference  %8.1f ms   (estimated: %zu x the reference run)\n", 1e3 * t_ref_table, s.runs.size());
    std::printf("    ratio      %8.1f x\n", t_ref_table / t_table);
    const MethodResult* c = res.result("centre_x", analysis::Axis::X, "none");
    if (c) std::printf("    sanity: centre std(DX) %.4f px (seed 0.0419)\n", c->metrics.step.std_before);
  } catch (const std::exception& e) {
    std::printf("bench_microstep: error: %s\n", e.what());
  }
  return 0;
}
