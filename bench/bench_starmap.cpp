// bench_starmap: star maps and whole-process frame output (issue 11, "Whole-
// process speed"), side by side in one run with a numpy + astropy program of
// the same physics (bench/reference/frames_numpy_astropy.py, Debian's
// python3-numpy and python3-astropy). Not a test: it prints timings, targets
// (PASS/MISS) and ratios, and always exits 0.
//
//   case                                         starsim                    reference                       target
//   (a) a BSC star map at a random attitude,     Starmap::frame + render    the script's per-map median     <= 30 ms
//       in-process (2048^2, V < 6.5, 18 deg)     (median of --attitudes)    (cone, astropy.wcs, erf stamps)
//   (b) process start                            starsim --version          python3 importing numpy+astropy <= 50 ms
//   (c) one 2048^2 FITS frame, whole process     starsim render --format    the script, frames --fits       <= 0.15 s, >= 8x
//   (d) one 2048^2 16-bit PNG, whole process     ... --format png           the script, frames --png
//   (e) 100 frames of 2048^2 in EXR+PNG+FITS     starsim render --frames    the script, 100 frames FITS+PNG <= 20 s
//       (with and without the EXR electrons plane)
//   (f) the embedded star map, whole process     starsim starmap            -
// Whole-process cases take the median of --repeat runs (the script's: of 3).
#include <CLI/CLI.hpp>
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "starsim/starmap/starmap.h"

#ifndef STARSIM_CLI
#error "STARSIM_CLI must name the starsim binary"
#endif
#ifndef STARSIM_REFERENCE
#error "STARSIM_REFERENCE must name bench/reference/frames_numpy_astropy.py"
#endif

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// Wall time (s) of a shell command; its stdout in `out`.
double run(const std::string& cmd, std::string* out = nullptr) {
  const auto t0 = Clock::now();
  FILE* p = popen(cmd.c_str(), "r");
  std::string text;
  if (p) {
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) text.append(buf, n);
    const int rc = pclose(p);
    if (rc != 0) std::printf("  (command failed, status %d: %s)\n", rc, cmd.c_str());
  }
  if (out) *out = text;
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double median_run(const std::string& cmd, int repeat) {
  std::vector<double> t;
  for (int i = 0; i < repeat; ++i) t.push_back(run(cmd));
  return median_of(t);
}

// The bench scenario: bench_render's physics (100 Gaussian stars, sigma 1 px) on 2048^2.
std::string bench_scenario(bool electrons_channel) {
  std::string s = R"([scene]
exposure_s = 0.1
frames = 1
seed = 5
[camera]
width_px = 2048
height_px = 2048
fov_x_deg = 18.0
[psf]
model = "gaussian"
sigma_px = 1.0
[detector]
prnu_rms = 0.01
background_e_per_px_s = 200.0
dark_current_e_per_s = 50.0
dsnu_e_per_s = 5.0
full_well_e = 18000.0
read_noise_e = 8.0
gain_e_per_dn = 5.0
bias_dn = 100.0
adc_bits = 12
[render]
max_radius_px = 16
[output]
)";
  s += std::string("electrons_channel = ") + (electrons_channel ? "true" : "false") + "\n";
  std::mt19937_64 g(1);
  std::uniform_real_distribution<double> pos(20, 2028), mag(2, 7);
  char buf[160];
  for (int i = 0; i < 100; ++i) {
    const double x = pos(g), y = pos(g), m = mag(g);
    std::snprintf(buf, sizeof buf, "[[star]]\nx_px = %.4f\ny_px = %.4f\nmagnitude = %.3f\n", x, y, m);
    s += buf;
  }
  return s;
}

void row(const char* what, double starsim, double ref, const char* unit, const std::string& target) {
  std::printf("  %-46s %10.4f %s   reference %10.4f %s   ratio %6.2f   %s\n", what, starsim, unit, ref, unit,
              starsim > 0 ? ref / starsim : 0.0, target.c_str());
}

std::string verdict(bool pass, const std::string& what) { return what + (pass ? ": PASS" : ": MISS"); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_starmap: star maps and whole-process frame output against numpy + astropy"};
  int attitudes = 20, repeat = 5, frames = 100, threads = 0;
  bool skip_long = false;
  app.add_option("--attitudes", attitudes, "random attitudes of case (a)");
  app.add_option("--repeat", repeat, "runs per whole-process case (median)");
  app.add_option("--frames", frames, "frames of case (e)");
  app.add_option("--threads", threads, "worker threads (0 = all cores)");
  app.add_flag("--skip-long", skip_long, "skip case (e)");
  CLI11_PARSE(app, argc, argv);
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  const std::string cli = STARSIM_CLI, py = std::string("/usr/bin/python3 ") + STARSIM_REFERENCE;
  const fs::path work = fs::temp_directory_path() / ("bench_starmap_" + std::to_string(::getpid()));
  fs::create_directories(work / "ref");
  {
    std::ifstream la("/proc/loadavg");
    std::string l;
    std::getline(la, l);
    std::printf("bench_starmap: 2048 x 2048 frames; load average %s\n", l.c_str());
  }

  // (a) In-process star maps.
  {
    // Orion's scenario with a random attitude per frame, no smear and no distortion, as the reference.
    auto scn = starsim::starmap::default_starmap_scenario();
    scn.attitude.random = true;
    scn.motion.rate_rad_s = {0, 0, 0};
    scn.base.camera.k1 = 0;
    const auto t0 = Clock::now();
    const starsim::starmap::Starmap map(scn);
    const double read_s = std::chrono::duration<double>(Clock::now() - t0).count();
    starsim::ImageF dn(map.scene().frame());
    std::vector<double> build, render, total;
    std::size_t stars = 0;
    for (int k = 0; k < attitudes; ++k) {
      const auto a = Clock::now();
      const auto f = map.frame(k, 11);
      const auto b = Clock::now();
      map.scene().with_stars(f.stars).render_into(dn, std::uint32_t(k), 11);
      const auto c = Clock::now();
      build.push_back(std::chrono::duration<double, std::milli>(b - a).count());
      render.push_back(std::chrono::duration<double, std::milli>(c - b).count());
      total.push_back(std::chrono::duration<double, std::milli>(c - a).count());
      stars += f.stars.size();
    }
    std::string out;
    run(py + " starmap --attitudes " + std::to_string(std::max(3, attitudes / 4)), &out);
    double ref_ms = 0;
    try {
      ref_ms = 1e3 * nlohmann::json::parse(out).at("per_map_median").get<double>();
    } catch (...) {
      std::printf("  (reference gave no timing: %s)\n", out.c_str());
    }
    std::printf("(a) BSC star map at a random attitude, in-process (catalogue read once: %.1f ms, %zu stars to V %.1f; "
                "%.1f stars per map)\n",
                1e3 * read_s, map.catalogue().stars.size(), scn.sky.mag_limit, double(stars) / attitudes);
    std::printf("    build %.2f ms + render %.2f ms (medians)\n", median_of(build), median_of(render));
    row("star map, median", median_of(total), ref_ms, "ms", verdict(median_of(total) <= 30, "<= 30 ms"));
  }

  // (b) Process start.
  {
    const double s = median_run(cli + " --version > /dev/null", std::max(repeat, 11));
    const double r = median_run("/usr/bin/python3 -c 'import numpy, astropy.io.fits'", 3);
    std::printf("(b) process start\n");
    row("starsim --version", 1e3 * s, 1e3 * r, "ms", verdict(s <= 0.05, "<= 50 ms"));
  }

  // (c), (d) One frame, whole process.
  {
    for (bool e : {false, true}) {
      std::ofstream(work / (e ? "bench_e.toml" : "bench.toml")) << bench_scenario(e);
    }
    const std::string scn = (work / "bench.toml").string();
    const std::string out = (work / "out").string();
    const std::string ref = (work / "ref").string();
    std::printf("(c) one 2048 x 2048 FITS frame, whole process (render, detector chain, truth, file)\n");
    const double s = median_run(cli + " render " + scn + " --out " + out + " --format fits --force -q", repeat);
    const double r = median_run(py + " frames " + ref + " --frames 1 --fits > /dev/null", 3);
    row("FITS frame", s, r, "s", verdict(s <= 0.15, "<= 0.15 s") + ", " + verdict(r / s >= 8, ">= 8x"));
    std::printf("(d) one 2048 x 2048 16-bit PNG frame, whole process\n");
    const double sp = median_run(cli + " render " + scn + " --out " + out + " --format png --force -q", repeat);
    const double rp = median_run(py + " frames " + ref + " --frames 1 --png > /dev/null", 3);
    row("PNG frame", sp, rp, "s", "");
  }

  // (e) 100 frames in all three formats.
  if (!skip_long) {
    const std::string out = (work / "out").string(), ref = (work / "ref").string(), n = std::to_string(frames);
    std::printf("(e) %d frames of 2048 x 2048 in EXR + PNG + FITS (reference: FITS + PNG; numpy + astropy write no EXR)\n",
                frames);
    const double r = run(py + " frames " + ref + " --frames " + n + " --fits --png > /dev/null");
    const double s = run(cli + " render " + (work / "bench.toml").string() + " --out " + out + " --frames " + n +
                         " --format exr,png,fits --force -q");
    row("frames, DN only", s, r, "s", verdict(s <= 20, "<= 20 s"));
    const double se = run(cli + " render " + (work / "bench_e.toml").string() + " --out " + out + " --frames " + n +
                          " --format exr,png,fits --force -q");
    row("frames, EXR with the electrons plane", se, r, "s", verdict(se <= 20, "<= 20 s"));
  }

  // (f) The embedded star map.
  {
    const double s = median_run(cli + " starmap --out " + (work / "map").string() + " --force -q", repeat);
    std::printf("(f) the embedded star map (Orion, smear, FITS + PNG + quick-look + regions), whole process: %.3f s\n", s);
  }
  std::error_code ec;
  fs::remove_all(work, ec);
  return 0;
}
