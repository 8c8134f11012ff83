// bench_extract: source extraction of 2048^2 BSC star maps (issue 12,
// "Benchmarks"), side by side in one run with SEP (Debian's python3-sep,
// bench/reference/extract_sep.py) on the same frames. Not a test: it prints
// timings, accuracy, ratios and targets (PASS/MISS), and always exits 0.
//
//   case                                   starsim                      reference                      target
//   (a) extraction of a 2048^2 star map,   analysis::extract, in-process SEP Background + extract +      <= 25 ms, >= 4x SEP
//       median over frames of the median   (gauss_fit centroids)         flux_radius + winpos
//       of --repeat runs
//   (b) position RMS of isolated stars     RMS of (x - truth) / CRB      the same for SEP's winpos      <= 1.1 x CRB
//       over the joint Cramer-Rao bound
// The frames: `starsim starmap --random` of the embedded Orion scenario
// without body rates (so the Gaussian PSF of sigma 0.9 px is the star's
// image and the CRB applies), V < 6.5. Isolated: no other star within 8 px,
// 5 px from the edges, unsaturated.
#include <CLI/CLI.hpp>
#include <tbb/global_control.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "starsim/analysis/crb.h"
#include "starsim/analysis/extract.h"
#include "starsim/io/csv.h"
#include "starsim/io/fits.h"

#ifndef STARSIM_CLI
#error "STARSIM_CLI must name the starsim binary"
#endif
#ifndef STARSIM_REFERENCE
#error "STARSIM_REFERENCE must name bench/reference/extract_sep.py"
#endif

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace starsim;

namespace {

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

struct Truth {
  double x, y, flux_e;
  bool saturated;
};

// The Orion scenario's camera (scenarios/starmap/orion.toml) for the CRB.
constexpr double kSigmaPx = 0.9, kExposureS = 0.1, kSkyE = (300.0 + 20.0) * kExposureS, kGainEPerDn = 5.0;
const double kReadE = std::sqrt(6.0 * 6.0 + kGainEPerDn * kGainEPerDn / 12.0);  // read noise and quantisation

// RMS over isolated truth stars of (position - truth) / joint CRB, both axes; n = stars used.
double rms_over_crb(const std::vector<Truth>& truth, const std::vector<std::array<double, 2>>& pos, int& n) {
  double s2 = 0;
  n = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const Truth& t = truth[i];
    if (t.saturated || t.x < 5 || t.y < 5 || t.x > 2042 || t.y > 2042) continue;
    bool isolated = true;
    for (std::size_t j = 0; j < truth.size() && isolated; ++j)
      isolated = j == i || std::hypot(truth[j].x - t.x, truth[j].y - t.y) > 8.0;
    if (!isolated) continue;
    const std::array<double, 2>* best = nullptr;
    double d = 1.5;
    for (const auto& p : pos)
      if (std::hypot(p[0] - t.x, p[1] - t.y) < d) {
        d = std::hypot(p[0] - t.x, p[1] - t.y);
        best = &p;
      }
    if (!best) continue;
    analysis::CrbParams c;
    c.flux_e = t.flux_e;
    c.sigma_px = kSigmaPx;
    c.background_e = kSkyE;
    c.read_noise_e = kReadE;
    c.x_px = t.x;
    c.y_px = t.y;
    const auto r = analysis::cramer_rao_bound(c);
    const double ex = ((*best)[0] - t.x) / r.sigma_x_joint_px, ey = ((*best)[1] - t.y) / r.sigma_y_joint_px;
    s2 += ex * ex + ey * ey;
    ++n;
  }
  return n ? std::sqrt(s2 / (2.0 * n)) : 0.0;
}

std::string verdict(bool pass, const std::string& what) { return what + (pass ? ": PASS" : ": MISS"); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_extract: source extraction of 2048^2 star maps against SEP"};
  int frames = 5, repeat = 5, threads = 0;
  app.add_option("--frames", frames, "random star maps");
  app.add_option("--repeat", repeat, "timed runs per frame (median)");
  app.add_option("--threads", threads, "worker threads (0 = all cores)");
  CLI11_PARSE(app, argc, argv);
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  const fs::path work = fs::temp_directory_path() / ("bench_extract_" + std::to_string(::getpid()));
  fs::create_directories(work);
  {
    std::ifstream la("/proc/loadavg");
    std::string l;
    std::getline(la, l);
    std::printf("bench_extract: %d random 2048^2 BSC star maps, %d runs each; load %s\n", frames, repeat, l.c_str());
  }
  const std::string map = (work / "map").string();
  const std::string cmd = std::string(STARSIM_CLI) + " starmap -q --random --frames " + std::to_string(frames) +
                          " --format fits --out " + map +
                          " --set 'motion.rate_deg_s=[0.0, 0.0, 0.0]' --set starmap.quicklook=false"
                          " --set starmap.regions=false";
  if (std::system(cmd.c_str()) != 0) {
    std::printf("  starsim starmap failed: %s\n", cmd.c_str());
    return 0;
  }
  // Truth per frame.
  const io::CsvTable tt = io::read_csv(fs::path(map) / "truth.csv");
  std::vector<std::vector<Truth>> truth(static_cast<std::size_t>(frames));
  const std::size_t cf = tt.column("frame"), cx = tt.column("x_px"), cy = tt.column("y_px"),
                    cfl = tt.column("flux_in_frame_e"), cin = tt.column("in_frame"), cs = tt.column("saturated");
  for (std::size_t r = 0; r < tt.rows(); ++r)
    if (tt.number(r, cin) == 1)
      truth[std::size_t(tt.number(r, cf))].push_back(
          {tt.number(r, cx), tt.number(r, cy), tt.number(r, cfl), tt.number(r, cs) != 0});

  std::vector<double> t_starsim;
  std::vector<std::vector<std::array<double, 2>>> pos(static_cast<std::size_t>(frames));
  std::string files;
  std::size_t sources = 0;
  for (int k = 0; k < frames; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%04d.fits", k);
    const fs::path f = fs::path(map) / name;
    files += " " + f.string();
    const auto ff = io::read_fits(f);
    analysis::ExtractParams p;
    p.gain_e_per_dn = *ff.meta.gain_e_per_dn;
    p.saturation_dn = *ff.meta.saturate_dn;
    std::vector<double> t;
    analysis::Extraction ex;
    for (int r = 0; r < repeat; ++r) {
      const auto t0 = Clock::now();
      ex = analysis::extract(ff.image, p);
      t.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
    }
    t_starsim.push_back(median_of(t));
    sources += ex.sources.size();
    for (const auto& s : ex.sources) pos[std::size_t(k)].push_back({s.x, s.y});
  }
  const fs::path sep_json = work / "sep.json";
  const std::string ref = std::string("/usr/bin/python3 ") + STARSIM_REFERENCE + " " + std::to_string(repeat) + " " +
                          sep_json.string() + files;
  double t_sep = 0;
  std::vector<std::vector<std::array<double, 2>>> sep_pos(static_cast<std::size_t>(frames));
  if (std::system(ref.c_str()) == 0) {
    std::ifstream in(sep_json);
    const auto j = nlohmann::json::parse(in);
    t_sep = median_of(j["median_s"].get<std::vector<double>>());
    for (int k = 0; k < frames; ++k)
      for (const auto& p : j["positions"][std::size_t(k)]) sep_pos[std::size_t(k)].push_back({p[0].get<double>(), p[1].get<double>()});
  } else {
    std::printf("  (the SEP reference failed or python3-sep is missing: %s)\n", ref.c_str());
  }
  // Accuracy: per frame, pooled by star count.
  int n_ss = 0, n_sep = 0;
  double rs = 0, rp = 0;
  {
    double s2 = 0, p2 = 0;
    for (int k = 0; k < frames; ++k) {
      int a = 0, b = 0;
      const double r1 = rms_over_crb(truth[std::size_t(k)], pos[std::size_t(k)], a);
      const double r2 = rms_over_crb(truth[std::size_t(k)], sep_pos[std::size_t(k)], b);
      s2 += r1 * r1 * a;
      p2 += r2 * r2 * b;
      n_ss += a;
      n_sep += b;
    }
    rs = n_ss ? std::sqrt(s2 / n_ss) : 0;
    rp = n_sep ? std::sqrt(p2 / n_sep) : 0;
  }
  const double ts = median_of(t_starsim);
  std::printf("  (a) extraction, in-process                  starsim %8.2f ms   SEP %8.2f ms   ratio %5.2f   %s, %s\n",
              1e3 * ts, 1e3 * t_sep, ts > 0 ? t_sep / ts : 0.0, verdict(ts <= 0.025, "<= 25 ms").c_str(),
              verdict(t_sep >= 4 * ts, ">= 4x SEP").c_str());
  std::printf("      sources per frame: %.1f\n", double(sources) / frames);
  std::printf("  (b) position RMS / CRB, isolated stars        starsim %6.3f (%d)   SEP winpos %6.3f (%d)   %s\n", rs,
              n_ss, rp, n_sep, verdict(rs <= 1.1, "<= 1.1").c_str());
  std::error_code ec;
  fs::remove_all(work, ec);
  return 0;
}
