// bench_render: starsim's renderer timed side by side with a plain reference
// implementation written here (issue 2, section "Benchmark"). Not a test: it
// prints timings, targets (PASS/MISS) and sanity lines, and always exits 0.
//
//   case (a): one 2048 x 2048 frame, 100 Gaussian stars (sigma 1 px), full chain
//   case (b): one micro-step experiment: 95 positions x 15 frames of a 32 x 32
//             window, the star moving 0.0316 px (1 arcsec on the seed's sensor)
//             per position, full chain
//
// Physics parameters, shared by both implementations:
//
//   parameter               unit      value    note
//   exposure_s              s         0.1
//   sigma_px                px        1.0      circular Gaussian PSF, 100 % fill factor
//   prnu_rms                1         0.01     fixed pattern
//   background_e_per_px_s   e-/px/s   200      -> 20 e- per pixel
//   dark_current_e_per_s    e-/s      50       -> 5 e- per pixel
//   dsnu_e_per_s            e-/s      5        fixed pattern
//   full_well_e             e-        18000    reached by the brightest stars of (a)
//   read_noise_e            e- rms    8
//   gain_e_per_dn           e-/DN     5
//   bias_dn                 DN        100
//   adc_bits                bit       12       0 .. 4095
//   photometry              -         docs/physics.md section 6 defaults (m = 6 -> 990.5 e-)
//
// The reference is what a straightforward program does: an expected-electrons
// image from per-pixel erf differences (4 std::erf per pixel), then one pass
// over every pixel with std::mt19937_64 and std::poisson_distribution /
// std::normal_distribution, sequential (one thread: mt19937_64 is a single
// stream). starsim runs on all cores by default (--threads N). Also printed:
// the stages of each case, the unbanded two-step path (expected_electrons +
// expose, for comparison), and with --reuse-memory the effect of keeping freed
// pages in the process (see README.md, "Memory").
#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <CLI/CLI.hpp>
#include <malloc.h>
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "starsim/core/image.h"
#include "starsim/core/rng.h"
#include "starsim/detector/counter_batch.h"
#include "starsim/detector/detector.h"
#include "starsim/render/scene.h"
#include "starsim/scene/scenario.h"

namespace {

using starsim::ImageD;
using starsim::ImageF;
using starsim::Window;
using Clock = std::chrono::steady_clock;

// Process CPU time (all threads), ms.
double process_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}
// Wall and process CPU time since construction, ms.
struct Stopwatch {
  Clock::time_point t0 = Clock::now();
  double c0 = process_cpu_ms();
  double wall() const { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }
  double cpu() const { return process_cpu_ms() - c0; }
};

double median_of(std::vector<double> s) {
  std::sort(s.begin(), s.end());
  const std::size_t n = s.size();
  return n == 0 ? 0.0 : (n % 2 ? s[n / 2] : 0.5 * (s[n / 2 - 1] + s[n / 2]));
}

struct Times {
  std::vector<double> ms, cpu_ms;
  void add(double wall, double cpu) { ms.push_back(wall); cpu_ms.push_back(cpu); }
  void add(const Stopwatch& w) { add(w.wall(), w.cpu()); }
  double median() const { return median_of(ms); }
  double min() const { return ms.empty() ? 0.0 : *std::min_element(ms.begin(), ms.end()); }
  double cpu_median() const { return median_of(cpu_ms); }
};

std::string load_average() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return f ? a + " " + b + " " + c : "unknown";
}

// ---------------------------------------------------------------------------
// Parameters shared by the scenario (starsim) and the reference.
struct Physics {
  int width = 2048, height = 2048;
  double exposure_s = 0.1;
  double sigma_px = 1.0;
  double prnu_rms = 0.01;
  double background_e_per_px_s = 200.0;
  double dark_current_e_per_s = 50.0;
  double dsnu_e_per_s = 5.0;
  double full_well_e = 18000.0;
  double read_noise_e = 8.0;
  double gain_e_per_dn = 5.0;
  double bias_dn = 100.0;
  int adc_bits = 12;
  // Photometry (docs/physics.md section 6): F0, D, tau, QE.
  double zero_point = 8.8e9, aperture_m = 0.03, transmission = 0.8, qe = 0.5;
  double flux_eps = 1e-9;  // star window: flux outside at most this

  // N_e = F0 10^(-0.4 m) (pi D^2 / 4) tau QE t (docs/physics.md section 6).
  double electrons(double mag) const {
    return zero_point * std::pow(10.0, -0.4 * mag) * std::numbers::pi * aperture_m * aperture_m / 4.0 *
           transmission * qe * exposure_s;
  }
  double max_dn() const { return double((1u << adc_bits) - 1u); }
};

struct StarDef {
  double x, y, mag;
};

std::string scenario_toml(const Physics& p, const std::vector<StarDef>& stars, std::uint64_t seed) {
  std::ostringstream o;
  o.precision(17);
  o << "[scene]\nexposure_s = " << p.exposure_s << "\nseed = " << seed << "\n"
    << "[camera]\nwidth_px = " << p.width << "\nheight_px = " << p.height << "\nfov_x_deg = 18.0\n"
    << "[photometry]\nzero_point_photons_per_s_m2 = " << p.zero_point << "\naperture_mm = " << p.aperture_m * 1e3
    << "\ntransmission = " << p.transmission << "\nqe = " << p.qe << "\n"
    << "[psf]\nmodel = \"gaussian\"\nsigma_px = " << p.sigma_px << "\n"
    << "[render]\nflux_eps = " << p.flux_eps << "\n"
    << "[detector]\nprnu_rms = " << p.prnu_rms << "\nbackground_e_per_px_s = " << p.background_e_per_px_s
    << "\ndark_current_e_per_s = " << p.dark_current_e_per_s << "\ndsnu_e_per_s = " << p.dsnu_e_per_s
    << "\nshot_noise = true\nfull_well_e = " << p.full_well_e << "\nread_noise_e = " << p.read_noise_e
    << "\ngain_e_per_dn = " << p.gain_e_per_dn << "\nbias_dn = " << p.bias_dn << "\nadc_bits = " << p.adc_bits
    << "\n";
  for (const auto& s : stars) o << "[[star]]\nx_px = " << s.x << "\ny_px = " << s.y << "\nmagnitude = " << s.mag << "\n";
  return o.str();
}

// ---------------------------------------------------------------------------
// The plain reference implementation.
namespace reference {

struct Star {
  double x, y, electrons;
};

// Half-size R of the star window: 2 erfc(R / (sqrt2 sigma)) = eps (bisection).
double window_radius(double sigma, double eps) {
  double lo = 0.0, hi = 40.0;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (2.0 * std::erfc(mid) > eps ? lo : hi) = mid;
  }
  return hi * std::numbers::sqrt2 * sigma;
}

// Pixels [floor(x - R), ceil(x + R)] of a star (the window rule of starsim's add_star).
Window star_window(const Star& s, double R) {
  const int x0 = int(std::floor(s.x - R)), y0 = int(std::floor(s.y - R));
  return {x0, y0, int(std::ceil(s.x + R)) - x0 + 1, int(std::ceil(s.y + R)) - y0 + 1};
}

// Expected electrons on window `win`, row-major: for each star and each pixel of
// its window, flux * P(x) * P(y), P = (erf(b / (sqrt2 sigma)) - erf(a / (sqrt2 sigma))) / 2.
std::vector<double> expected(const Window& win, const std::vector<Star>& stars, double sigma, double R) {
  std::vector<double> e(win.pixels(), 0.0);
  const double k = 1.0 / (std::numbers::sqrt2 * sigma);
  for (const Star& s : stars) {
    const Window w = star_window(s, R).intersect(win);
    for (int y = w.y0; y < w.y1(); ++y)
      for (int x = w.x0; x < w.x1(); ++x) {
        const double px = 0.5 * (std::erf((x + 0.5 - s.x) * k) - std::erf((x - 0.5 - s.x) * k));
        const double py = 0.5 * (std::erf((y + 0.5 - s.y) * k) - std::erf((y - 0.5 - s.y) * k));
        e[std::size_t(y - win.y0) * std::size_t(win.width) + std::size_t(x - win.x0)] += s.electrons * px * py;
      }
  }
  return e;
}

// Fixed patterns: gain 1 + PRNU and dark rate (e-/s) incl. DSNU, from their own engines.
struct Pattern {
  std::vector<float> gain, dark;
};

Pattern make_pattern(const Physics& p, std::size_t n, std::uint64_t seed) {
  std::mt19937_64 eg(seed ^ 0x5052u), ed(seed ^ 0x4453u);
  std::normal_distribution<double> ng, nd;
  Pattern pat{std::vector<float>(n), std::vector<float>(n)};
  for (std::size_t i = 0; i < n; ++i) {
    pat.gain[i] = float(std::max(0.0, 1.0 + p.prnu_rms * ng(eg)));
    pat.dark[i] = float(std::max(0.0, p.dark_current_e_per_s + p.dsnu_e_per_s * nd(ed)));
  }
  return pat;
}

// The chain per pixel; without `pat` the fixed patterns are drawn inline.
void expose(const Physics& p, const std::vector<double>& e, std::mt19937_64& shot, const Pattern* pat,
            std::uint64_t seed, std::vector<float>& out) {
  std::mt19937_64 eg(seed ^ 0x5052u), ed(seed ^ 0x4453u);
  std::normal_distribution<double> ng, nd, nr;
  const double t = p.exposure_s, max_dn = p.max_dn();
  out.resize(e.size());
  for (std::size_t i = 0; i < e.size(); ++i) {
    const double gain = pat ? double(pat->gain[i]) : std::max(0.0, 1.0 + p.prnu_rms * ng(eg));
    const double dark = pat ? double(pat->dark[i]) : std::max(0.0, p.dark_current_e_per_s + p.dsnu_e_per_s * nd(ed));
    const double mu = (e[i] + p.background_e_per_px_s * t) * gain + dark * t;
    double n = mu > 0.0 ? double(std::poisson_distribution<long long>(mu)(shot)) : 0.0;
    n = std::min(n, p.full_well_e);
    n += p.read_noise_e * nr(shot);
    const double dn = std::floor(p.bias_dn + n / p.gain_e_per_dn + 0.5);
    out[i] = float(std::clamp(dn, 0.0, max_dn));
  }
}

}  // namespace reference

// ---------------------------------------------------------------------------
// Sanity statistics.

// Variance of a sum of DN over `npix` pixels and `frames` frames of one
// implementation, from the expected electrons: sum_e = sum over frames and
// pixels of e, sum_pat2 = sum over pixels of (sum over frames of e)^2 (the
// PRNU pattern is the same in every frame). Shot + read + quantisation per
// draw, PRNU and DSNU once per pixel; full-well clipping only lowers it.
double dn_sum_variance(const Physics& p, double sum_e, double sum_pat2, double npix, double frames) {
  const double g2 = p.gain_e_per_dn * p.gain_e_per_dn, t = p.exposure_s;
  const double flat = (p.background_e_per_px_s + p.dark_current_e_per_s) * t;
  double v = (sum_e + frames * npix * (flat + p.read_noise_e * p.read_noise_e)) / g2 + frames * npix / 12.0;
  v += p.prnu_rms * p.prnu_rms * sum_pat2 / g2;
  v += npix * std::pow(frames * p.dsnu_e_per_s * t, 2) / g2;
  return v;
}

void print_z(const char* what, double a, double b, double var_one) {
  const double z = (a - b) / std::sqrt(2.0 * var_one);
  std::printf("  sanity: %-38s starsim %.6g, reference %.6g, z = %+.2f  %s\n", what, a, b, z,
              std::abs(z) < 4.0 ? "(consistent, |z| < 4)" : "(INCONSISTENT)");
}

template <class T>
double sum_of(const T* v, std::size_t n) {
  double s = 0.0;
  for (std::size_t i = 0; i < n; ++i) s += double(v[i]);
  return s;
}

void print_row(const char* name, const Times& t) {
  std::printf("  %-58s %9.2f %9.2f %9.2f\n", name, t.median(), t.min(), t.cpu_median());
}

void print_target(const char* what, bool pass, const std::string& detail) {
  std::printf("  target %-46s %-24s %s\n", what, detail.c_str(), pass ? "PASS" : "MISS");
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// Deterministic star field: CounterRng(seed, Stream::Scene, 0, star).
std::vector<StarDef> star_field(const Physics& p, int n, std::uint64_t seed, double margin, double mag_lo,
                                double mag_hi) {
  std::vector<StarDef> s;
  for (int k = 0; k < n; ++k) {
    starsim::CounterRng r(seed, starsim::Stream::Scene, 0, std::uint64_t(k));
    const double ux = r.uniform(), uy = r.uniform(), um = r.uniform();
    s.push_back({margin + ux * (p.width - 1 - 2 * margin), margin + uy * (p.height - 1 - 2 * margin),
                 mag_lo + um * (mag_hi - mag_lo)});
  }
  return s;
}

// starsim's frame renderer: Scene::render_into, bands of rows in parallel
// (no full-frame double image), into a frame buffer (a 16 MB float image:
// below glibc's mmap threshold, so freed and re-obtained without page faults).
ImageF render_banded(const starsim::render::Scene& scene, std::uint64_t seed, std::uint32_t frame_index,
                     const starsim::detector::FixedPattern* fp) {
  ImageF out(scene.frame());
  scene.render_into(out, frame_index, seed, fp);
  return out;
}

// First touch of fresh memory: a 32 MB block (one 2048^2 ImageD) allocated and
// zeroed twice in a row, fresh from the OS and then re-used. On this VM the
// first costs far more than the write itself (page faults), see README.md.
void memory_probe() {
  const std::size_t n = std::size_t(4) << 20;
  double fresh = 0, warm = 0;
  {
    const Stopwatch sw;
    std::vector<double> v(n, 0.0);
    fresh = sw.wall();
    const Stopwatch sw2;
    std::fill(v.begin(), v.end(), 1.0);
    warm = sw2.wall();
    if (v[n / 2] != 1.0) std::printf("impossible\n");
  }
  std::printf("  memory: zero-filling a fresh 32 MB block %.1f ms (%.1f us per 4 kB page); rewriting it %.1f ms\n",
              fresh, fresh * 1e3 / double(n * 8 / 4096), warm);
}

// ---------------------------------------------------------------------------
// Case (a): one full frame.
void case_a(const Physics& p, std::uint64_t seed, int reps) {
  namespace ss = starsim;
  const int nstars = 100;
  const auto defs = star_field(p, nstars, seed, 8.0, 0.0, 9.0);
  const ss::render::Scene scene(ss::scene::parse_scenario(scenario_toml(p, defs, seed), "bench_a.toml"));
  const auto& det = scene.detector();
  const Window frame = scene.frame();
  const std::size_t npix = frame.pixels();

  std::vector<reference::Star> rstars;
  double max_e_rel = 0.0, emin = 1e300, emax = 0.0;
  for (std::size_t k = 0; k < defs.size(); ++k) {
    rstars.push_back({defs[k].x, defs[k].y, p.electrons(defs[k].mag)});
    max_e_rel = std::max(max_e_rel, std::abs(scene.stars()[k].electrons / rstars[k].electrons - 1.0));
    emin = std::min(emin, rstars[k].electrons);
    emax = std::max(emax, rstars[k].electrons);
  }
  const double R = reference::window_radius(p.sigma_px, p.flux_eps);

  std::printf("\n(a) one %d x %d frame, %d stars (sigma %.1f px, magnitudes 0..9 = %.0f..%.0f e-), full chain, %d repetitions\n",
              p.width, p.height, nstars, p.sigma_px, emin, emax, reps);
  std::printf("    starsim = Scene::render_into(frame buffer, ...): bands of rows in parallel\n");

  // Fixed pattern for the "precomputed" variant: built once, OUTSIDE the timed region.
  Times t_fp;
  ss::detector::FixedPattern fp;
  for (int r = 0; r < 3; ++r) {
    const Stopwatch sw;
    fp = det.fixed_pattern(seed, frame);
    t_fp.add(sw);
  }
  const reference::Pattern rpat = reference::make_pattern(p, npix, seed);

  Times t_full, t_full_ee, t_full_ex, t_pre, t_pre_ex, t_ref, t_ref_ee, t_ref_ex, t_refpre;
  ImageD e_last;
  ImageF dn_full, dn_pre;
  std::vector<double> re_last;
  std::vector<float> rdn_full, rdn_pre;
  for (int r = -1; r < reps; ++r) {  // r = -1: warm-up, not recorded
    const bool rec = r >= 0;
    {
      const Stopwatch sw;
      ImageD e = scene.expected_electrons(frame);
      const double w1 = sw.wall(), c1 = sw.cpu();
      ImageF dn = det.expose(e, p.exposure_s, seed, 0);
      if (rec) { t_full.add(sw); t_full_ee.add(w1, c1); t_full_ex.add(sw.wall() - w1, sw.cpu() - c1); }
      dn_full = std::move(dn);
    }
    {
      const Stopwatch sw;
      ImageD e = scene.expected_electrons(frame);
      const double w1 = sw.wall(), c1 = sw.cpu();
      ImageF dn = det.expose(e, p.exposure_s, seed, 0, &fp);
      if (rec) { t_pre.add(sw); t_pre_ex.add(sw.wall() - w1, sw.cpu() - c1); }
      dn_pre = std::move(dn);
      e_last = std::move(e);
    }
    {
      const Stopwatch sw;
      std::vector<double> e = reference::expected(frame, rstars, p.sigma_px, R);
      const double w1 = sw.wall(), c1 = sw.cpu();
      std::mt19937_64 shot(seed);
      std::vector<float> dn;
      reference::expose(p, e, shot, nullptr, seed, dn);
      if (rec) { t_ref.add(sw); t_ref_ee.add(w1, c1); t_ref_ex.add(sw.wall() - w1, sw.cpu() - c1); }
      rdn_full = std::move(dn);
      re_last = std::move(e);
    }
    {
      const Stopwatch sw;
      std::vector<double> e = reference::expected(frame, rstars, p.sigma_px, R);
      std::mt19937_64 shot(seed);
      std::vector<float> dn;
      reference::expose(p, e, shot, &rpat, seed, dn);
      if (rec) t_refpre.add(sw);
      rdn_pre = std::move(dn);
    }
  }

  // Sub-stages of starsim, each timed alone: fresh full-frame images (allocation
  // + first touch), the 100 add_star calls into an existing image, expose into a
  // frame whose input is reused.
  // starsim's renderer (Scene::render_into), timed the same way (on the fly and precomputed pattern).
  Times t_band, t_band_pre;
  ImageF dn_band, dn_band_pre;
  for (int r = -1; r < reps; ++r) {
    {
      const Stopwatch sw;
      ImageF dn = render_banded(scene, seed, 0, nullptr);
      if (r >= 0) t_band.add(sw);
      dn_band = std::move(dn);
    }
    {
      const Stopwatch sw;
      ImageF dn = render_banded(scene, seed, 0, &fp);
      if (r >= 0) t_band_pre.add(sw);
      dn_band_pre = std::move(dn);
    }
  }

  Times t_alloc_d, t_alloc_f, t_stars;
  for (int r = 0; r < std::max(3, reps / 2); ++r) {
    {
      const Stopwatch sw;
      ImageD img(frame, 0.0);
      t_alloc_d.add(sw);
      const Stopwatch sw2;
      for (const auto& st : scene.stars())
        ss::render::add_star(img, *st.psf, st.x_px, st.y_px, st.electrons, det.aperture(), scene.settings());
      t_stars.add(sw2);
    }
    const Stopwatch sw;
    ImageF f(frame);
    t_alloc_f.add(sw);
  }

  std::printf("  %-58s %9s %9s %9s\n", "", "median ms", "min ms", "CPU ms");
  print_row("starsim Scene::render_into, pattern on the fly (JUDGED)", t_band);
  print_row("starsim Scene::render_into, pattern precomputed*", t_band_pre);
  print_row("starsim unbanded expected_electrons + expose, on the fly", t_full);
  print_row("starsim unbanded expected_electrons + expose, precomputed*", t_pre);
  print_row("reference, patterns drawn inline (1 thread)", t_ref);
  print_row("reference, patterns precomputed (1 thread)", t_refpre);
  const double ratio = t_ref.median() / t_band.median(), ratio_pre = t_refpre.median() / t_band_pre.median();
  std::printf("  ratio reference/starsim (medians): %.1fx on the fly, %.1fx with precomputed patterns\n", ratio, ratio_pre);
  std::printf("  ratio reference/starsim (CPU time): %.1fx on the fly, %.1fx with precomputed patterns\n",
              t_ref.cpu_median() / t_band.cpu_median(), t_refpre.cpu_median() / t_band_pre.cpu_median());
  print_target("(a) median <= 40 ms, pattern on the fly", t_band.median() <= 40.0, fmt("%.1f ms", t_band.median()));
  print_target("(a) ratio >= 5x, pattern on the fly", ratio >= 5.0, fmt("%.1fx", ratio));
  print_target("(a) median <= 40 ms, pattern precomputed*", t_band_pre.median() <= 40.0, fmt("%.1f ms", t_band_pre.median()));
  print_target("(a) ratio >= 5x, patterns precomputed*", ratio_pre >= 5.0, fmt("%.1fx", ratio_pre));
  std::printf("  * Detector::fixed_pattern(seed, frame) built once outside the timed region (%.1f ms median)\n",
              t_fp.median());

  const double px = double(npix);
  std::printf("  stages (median wall ms, wall ns/px, CPU ns/px summed over threads):\n");
  auto stage = [&](const char* name, const Times& t) {
    std::printf("    %-56s %8.2f ms %7.2f ns/px %7.2f ns/px CPU\n", name, t.median(), t.median() * 1e6 / px,
                t.cpu_median() * 1e6 / px);
  };
  stage("starsim Scene::expected_electrons", t_full_ee);
  stage("  of which: ImageD(2048x2048, 0.0) fresh allocation", t_alloc_d);
  stage("  of which: 100 x render::add_star into it", t_stars);
  stage("starsim Detector::expose, pattern on the fly", t_full_ex);
  stage("starsim Detector::expose, pattern precomputed", t_pre_ex);
  stage("  of which: ImageF(2048x2048) fresh allocation (output)", t_alloc_f);
  stage("starsim Detector::fixed_pattern (not in the timings)", t_fp);
  stage("reference expected image (erf), 1 thread", t_ref_ee);
  stage("reference noise pass, patterns inline, 1 thread", t_ref_ex);

  // ---- sanity ----
  double max_diff = 0.0, peak = 0.0;
  for (std::size_t i = 0; i < npix; ++i) {
    max_diff = std::max(max_diff, std::abs(e_last.data()[i] - re_last[i]));
    peak = std::max(peak, re_last[i]);
  }
  std::printf("  sanity: star electrons: starsim photometry vs reference formula, max relative diff %.1e\n", max_e_rel);
  std::printf("  sanity: expected electrons: total starsim %.6g, reference %.6g; max |diff| %.2e e- (peak %.0f e-)\n",
              sum_of(e_last.data(), npix), sum_of(re_last.data(), npix), max_diff, peak);
  std::printf("  sanity: Scene::render_into identical to Scene::expected_electrons + expose: %s\n",
              std::equal(dn_full.data(), dn_full.data() + npix, dn_band.data()) &&
                      std::equal(dn_full.data(), dn_full.data() + npix, dn_band_pre.data())
                  ? "yes"
                  : "NO");
  std::printf("  sanity: starsim DN identical with and without precomputed pattern: %s\n",
              std::equal(dn_full.data(), dn_full.data() + npix, dn_pre.data()) ? "yes" : "NO");
  // Star-window pixels vs the rest.
  std::vector<char> mask(npix, 0);
  for (const auto& s : rstars) {
    const Window w = reference::star_window(s, R).intersect(frame);
    for (int y = w.y0; y < w.y1(); ++y)
      for (int x = w.x0; x < w.x1(); ++x) mask[std::size_t(y) * std::size_t(frame.width) + std::size_t(x)] = 1;
  }
  double s_in = 0, r_in = 0, s_out = 0, r_out = 0, s_out2 = 0, r_out2 = 0, e_in = 0, e2_in = 0, n_in = 0, n_out = 0;
  for (std::size_t i = 0; i < npix; ++i) {
    const double a = dn_full.data()[i], b = rdn_full[i];
    if (mask[i]) {
      s_in += a; r_in += b; n_in += 1;
      e_in += e_last.data()[i];
      e2_in += e_last.data()[i] * e_last.data()[i];
    } else {
      s_out += a; r_out += b; n_out += 1;
      s_out2 += a * a; r_out2 += b * b;
    }
  }
  print_z("DN sum over star windows", s_in, r_in, dn_sum_variance(p, e_in, e2_in, n_in, 1));
  print_z("DN sum over the background", s_out, r_out, dn_sum_variance(p, 0.0, 0.0, n_out, 1));
  const double var_s = s_out2 / n_out - std::pow(s_out / n_out, 2), var_r = r_out2 / n_out - std::pow(r_out / n_out, 2);
  const double var_x = ((p.background_e_per_px_s + p.dark_current_e_per_s) * p.exposure_s +
                        p.read_noise_e * p.read_noise_e + std::pow(p.dsnu_e_per_s * p.exposure_s, 2) +
                        std::pow(p.prnu_rms * p.background_e_per_px_s * p.exposure_s, 2)) /
                           (p.gain_e_per_dn * p.gain_e_per_dn) + 1.0 / 12.0;
  std::printf("  sanity: background DN variance: starsim %.4f, reference %.4f, model %.4f DN^2 (+-%.1f%% at 4 sigma)\n",
              var_s, var_r, var_x, 400.0 * std::sqrt(2.0 / n_out));
}

// ---------------------------------------------------------------------------
// Case (b): one micro-step experiment on a 32 x 32 window.
void case_b(const Physics& p, std::uint64_t seed, int reps) {
  namespace ss = starsim;
  constexpr int kPositions = 95, kFrames = 15, kSize = 32;
  constexpr double kStep = 0.0316;  // px per position (1 arcsec at 31.6 arcsec/px)
  const Window win{1008, 1008, kSize, kSize};
  const double x_start = 1022.6, y_star = 1024.3, mag = 2.5;
  const ss::render::Scene scene(
      ss::scene::parse_scenario(scenario_toml(p, {{x_start, y_star, mag}}, seed), "bench_b.toml"));
  const auto& det = scene.detector();
  const auto& star = scene.stars().at(0);
  const auto ap = det.aperture();
  const auto& settings = scene.settings();
  const double R = reference::window_radius(p.sigma_px, p.flux_eps);
  const double ref_e = p.electrons(mag);
  const int nframes = kPositions * kFrames;
  const std::size_t npix = win.pixels();

  std::printf("\n(b) micro-step experiment: %d positions x %d frames of a %dx%d window, star m = %.1f (%.0f e-)\n"
              "    moving %.4f px per position, full chain, %d repetitions\n",
              kPositions, kFrames, kSize, kSize, mag, star.electrons, kStep, reps);
  std::printf("    starsim = Detector::fixed_pattern(window) once + per position render::add_star, then 15 x\n"
              "    Detector::expose from that expected image; all inside the timing\n");

  // The window half-size once per run, as the micro-step renderer does.
  const double star_radius = ss::render::window_radius_px(*star.psf, settings);
  std::vector<double> sum_s(nframes), sum_s2(nframes), sum_r(nframes);
  auto run_starsim = [&](bool parallel_positions, std::vector<double>& sums) {
    const ss::detector::FixedPattern fp = det.fixed_pattern(seed, win);
    auto position = [&](int k) {
      ImageD img(win, 0.0);
      ss::render::add_star(img, *star.psf, x_start + k * kStep, y_star, star.electrons, ap, star_radius);
      for (int f = 0; f < kFrames; ++f) {
        const std::uint32_t frame = std::uint32_t(k * kFrames + f);
        const ImageF dn = det.expose(img, p.exposure_s, seed, frame, &fp);
        sums[frame] = sum_of(dn.data(), dn.size());
      }
    };
    if (parallel_positions)
      tbb::parallel_for(0, kPositions, position);
    else
      for (int k = 0; k < kPositions; ++k) position(k);
  };
  auto run_reference = [&]() {
    const reference::Pattern pat = reference::make_pattern(p, npix, seed);
    std::mt19937_64 shot(seed);
    std::vector<float> dn;
    for (int k = 0; k < kPositions; ++k) {
      const std::vector<double> e = reference::expected(win, {{x_start + k * kStep, y_star, ref_e}}, p.sigma_px, R);
      for (int f = 0; f < kFrames; ++f) {
        reference::expose(p, e, shot, &pat, seed, dn);
        sum_r[std::size_t(k * kFrames + f)] = sum_of(dn.data(), dn.size());
      }
    }
  };

  Times t_par, t_ser, t_ref;
  for (int r = -1; r < reps; ++r) {  // r = -1: warm-up, not recorded
    {
      const Stopwatch sw;
      run_starsim(true, sum_s);
      if (r >= 0) t_par.add(sw);
    }
    {
      const Stopwatch sw;
      run_starsim(false, sum_s2);
      if (r >= 0) t_ser.add(sw);
    }
    {
      const Stopwatch sw;
      run_reference();
      if (r >= 0) t_ref.add(sw);
    }
  }
  std::printf("  %-58s %9s %9s %9s\n", "", "median ms", "min ms", "CPU ms");
  print_row("starsim, positions in parallel (tbb::parallel_for) (JUDGED)", t_par);
  print_row("starsim, positions in sequence (parallel rows inside expose)", t_ser);
  print_row("reference (1 thread)", t_ref);
  const double ratio = t_ref.median() / t_par.median();
  std::printf("  ratio reference/starsim (medians): %.1fx (positions in sequence: %.1fx); CPU time: %.1fx\n", ratio,
              t_ref.median() / t_ser.median(), t_ref.cpu_median() / t_par.cpu_median());
  print_target("(b) median <= 15 ms", t_par.median() <= 15.0, fmt("%.1f ms", t_par.median()));
  print_target("(b) ratio >= 5x", ratio >= 5.0, fmt("%.1fx", ratio));

  // Stage breakdown on ONE thread (task_arena of 1): wall and CPU per experiment.
  Times st_fp, st_add, st_exp, st_call;
  double sink = 0;
  tbb::task_arena one(1);
  one.execute([&] {
    for (int r = 0; r < reps; ++r) {
      {
        const Stopwatch sw;
        const ss::detector::FixedPattern fp0 = det.fixed_pattern(seed, win);
        st_fp.add(sw);
      }
      const ss::detector::FixedPattern fp = det.fixed_pattern(seed, win);
      double add_w = 0, add_c = 0, exp_w = 0, exp_c = 0;
      for (int k = 0; k < kPositions; ++k) {
        const Stopwatch sw;
        ImageD img(win, 0.0);
        ss::render::add_star(img, *star.psf, x_start + k * kStep, y_star, star.electrons, ap, star_radius);
        add_w += sw.wall();
        add_c += sw.cpu();
        const Stopwatch sw2;
        for (int f = 0; f < kFrames; ++f) {
          const ImageF dn = det.expose(img, p.exposure_s, seed, std::uint32_t(k * kFrames + f), &fp);
          sink += dn.data()[0];
        }
        exp_w += sw2.wall();
        exp_c += sw2.cpu();
      }
      st_add.add(add_w, add_c);
      st_exp.add(exp_w, exp_c);
      // The per-call cost of expose alone: the same 1425 calls on a 1 x 1 window.
      const Window one_px{1024, 1024, 1, 1};
      const ss::detector::FixedPattern fp1 = det.fixed_pattern(seed, one_px);
      const ImageD e1(one_px, 100.0);
      const Stopwatch sw;
      for (int f = 0; f < nframes; ++f) sink += det.expose(e1, p.exposure_s, seed, std::uint32_t(f), &fp1).data()[0];
      st_call.add(sw);
    }
  });
  if (sink < 0) std::printf("impossible\n");  // keeps the stage results alive
  const double frames_px = double(nframes) * double(npix);
  std::printf("  stages on ONE thread (median per experiment; wall, CPU):\n");
  std::printf("    %-52s %8.3f ms %8.3f ms CPU\n", "Detector::fixed_pattern (32x32, once)", st_fp.median(),
              st_fp.cpu_median());
  std::printf("    %-52s %8.3f ms %8.3f ms CPU %7.2f us/position CPU\n", "ImageD + render::add_star (95 positions)",
              st_add.median(), st_add.cpu_median(), st_add.cpu_median() * 1e3 / kPositions);
  std::printf("    %-52s %8.3f ms %8.3f ms CPU %7.2f us/frame %6.2f ns/px CPU\n", "Detector::expose (1425 frames)",
              st_exp.median(), st_exp.cpu_median(), st_exp.cpu_median() * 1e3 / nframes,
              st_exp.cpu_median() * 1e6 / frames_px);
  std::printf("    %-52s %8.3f ms %8.3f ms CPU %7.2f us/call (fixed cost per expose call)\n",
              "  of which: per-call cost (1425 calls on a 1x1 window)", st_call.median(), st_call.cpu_median(),
              st_call.cpu_median() * 1e3 / nframes);

  // ---- sanity: grand DN sum over all frames ----
  double sum_e = 0.0, sum_pat2 = 0.0;
  std::vector<double> pix_total(npix, 0.0);
  for (int k = 0; k < kPositions; ++k) {
    ImageD img(win, 0.0);
    ss::render::add_star(img, *star.psf, x_start + k * kStep, y_star, star.electrons, ap, star_radius);
    const auto re = reference::expected(win, {{x_start + k * kStep, y_star, ref_e}}, p.sigma_px, R);
    for (std::size_t i = 0; i < npix; ++i) {
      sum_e += kFrames * img.data()[i];
      pix_total[i] += kFrames * img.data()[i];
    }
    if (k == 0 || k == kPositions - 1) {
      double md = 0.0;
      for (std::size_t i = 0; i < npix; ++i) md = std::max(md, std::abs(img.data()[i] - re[i]));
      std::printf("  sanity: expected electrons at position %2d: max |starsim - reference| = %.2e e-\n", k, md);
    }
  }
  for (double v : pix_total) sum_pat2 += v * v;
  const double v1 = dn_sum_variance(p, sum_e, sum_pat2, double(npix), double(nframes));
  print_z("DN sum over all 1425 frames", sum_of(sum_s.data(), sum_s.size()), sum_of(sum_r.data(), sum_r.size()), v1);
  std::printf("  sanity: starsim DN sums identical for parallel and sequential positions: %s\n",
              std::equal(sum_s.begin(), sum_s.end(), sum_s2.begin()) ? "yes" : "NO");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"starsim rendering benchmark: starsim vs a plain reference implementation (issue 2)"};
  int threads = int(tbb::info::default_concurrency());
  int reps_a = 11, reps_b = 7;
  std::uint64_t seed = 20170717;
  std::string only = "ab";
  app.add_option("--threads", threads, "TBB threads for starsim (default: all cores)")->check(CLI::PositiveNumber);
  app.add_option("--reps-a", reps_a, "repetitions of case (a)")->check(CLI::PositiveNumber);
  app.add_option("--reps-b", reps_b, "repetitions of case (b)")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "random seed");
  app.add_option("--cases", only, "cases to run: a, b or ab");
  int frame_px = 2048;
  app.add_option("--frame-px", frame_px, "case (a) frame size (profiling only; the target is for 2048)")
      ->check(CLI::Range(64, 2048));
  bool reuse_memory = false;
  app.add_flag("--reuse-memory", reuse_memory,
               "keep freed memory in the process (mallopt), so a new frame re-uses the last one's pages "
               "(an environment experiment for both implementations; not the judged configuration)");
  CLI11_PARSE(app, argc, argv);
  if (reuse_memory) {
    // glibc: big blocks from the heap instead of mmap, and never trimmed back to the OS.
    if (mallopt(M_MMAP_MAX, 0) != 1 || mallopt(M_TRIM_THRESHOLD, 1 << 30) != 1)
      std::printf("bench_render: mallopt failed; --reuse-memory has no effect\n");
  }

  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  Physics p;
  p.width = p.height = frame_px;
  std::printf("bench_render: starsim vs plain reference (per-pixel erf + std::mt19937_64)\n");
  std::printf("  threads: starsim %d (cores: %d), reference 1; Philox path: %s; seed %llu\n",
              int(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)),
              int(tbb::info::default_concurrency()),
              starsim::detector::counter_blocks_isa(), static_cast<unsigned long long>(seed));
  std::printf("  load average at start: %s\n", load_average().c_str());
  std::printf("  allocator: %s\n", reuse_memory ? "--reuse-memory (freed frames stay in the process)"
                                                 : "glibc default (large images come fresh from the OS)");
  memory_probe();
  try {
    if (only.find('a') != std::string::npos) case_a(p, seed, reps_a);
    if (only.find('b') != std::string::npos) case_b(p, seed, reps_b);
  } catch (const std::exception& e) {
    std::printf("bench_render: error: %s\n", e.what());
  }
  std::printf("\n  load average at end: %s\n", load_average().c_str());
  std::printf("  (targets are judged by humans: the machine is shared; this program always exits 0)\n");
  return 0;
}
