// bench_attitude: star identification and attitude (issue 12, "Benchmarks"),
// side by side in one run with plain references. Not a test: it prints
// timings, ratios and targets (PASS/MISS), and always exits 0.
//
//   case                                   starsim                          reference                       target
//   (a) lost-in-space identification +     identify_lost_in_space (pyramid, the same triangles found by a   <= 5 ms
//       attitude per frame, BSC to V 6,    k-vector) + solve_attitude       plain scan of every catalogue
//       18 deg field, 0.05 px noise                                         pair per side, then the SVD
//   (b) the 1000-attitude Monte Carlo,     starsim attitude --attitudes N   starsim starmap + starsim       <= 60 s
//       whole process (seed sensor)        (in-process)                     extract on files, per frame
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "starsim/analysis/attitude_solve.h"
#include "starsim/analysis/star_id.h"
#include "starsim/core/rng.h"
#include "starsim/sky/catalogue.h"

#ifndef STARSIM_CLI
#error "STARSIM_CLI must name the starsim binary"
#endif

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace starsim;
using Eigen::Matrix3d;
using Eigen::Vector3d;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0, kArcsec = kDeg / 3600.0;

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

double seconds(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double run(const std::string& cmd) {
  const auto t0 = Clock::now();
  if (std::system(cmd.c_str()) != 0) std::printf("  (command failed: %s)\n", cmd.c_str());
  return seconds(t0);
}

Matrix3d random_rotation(CounterRng& r) {
  const double u1 = r.uniform(), u2 = 2 * std::numbers::pi * r.uniform(), u3 = 2 * std::numbers::pi * r.uniform();
  return Eigen::Quaterniond(std::sqrt(u1) * std::cos(u3), std::sqrt(1 - u1) * std::sin(u2),
                            std::sqrt(1 - u1) * std::cos(u2), std::sqrt(u1) * std::sin(u3))
      .normalized()
      .toRotationMatrix();
}

double angle(const Vector3d& a, const Vector3d& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

// The plain reference: the first observed triangle whose three sides match
// catalogue pairs (each found by scanning every pair) with one catalogue
// triangle of the right handedness and a fourth star that agrees, then SVD.
bool plain_identify(const std::vector<Vector3d>& obs, const analysis::StarCatalogIndex& idx, double tol,
                    Matrix3d& A) {
  const auto& cat = idx.directions();
  const std::size_t n = std::min<std::size_t>(obs.size(), 8);
  auto scan = [&](double t) {
    std::vector<std::size_t> out;
    const double lo = std::cos(t + tol), hi = std::cos(std::max(t - tol, 0.0));
    for (std::size_t k = 0; k < idx.pairs(); ++k)
      if (idx.pair_cos(k) >= lo && idx.pair_cos(k) <= hi) out.push_back(k);
    return out;
  };
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      for (std::size_t k = j + 1; k < n; ++k) {
        const auto ij = scan(angle(obs[i], obs[j])), ik = scan(angle(obs[i], obs[k])), jk = scan(angle(obs[j], obs[k]));
        const double hand = obs[i].dot(obs[j].cross(obs[k]));
        for (std::size_t a : ij)
          for (int o = 0; o < 2; ++o) {
            const std::uint32_t I = o ? idx.pair_b(a) : idx.pair_a(a), J = o ? idx.pair_a(a) : idx.pair_b(a);
            for (std::size_t b : ik) {
              if (idx.pair_a(b) != I && idx.pair_b(b) != I) continue;
              const std::uint32_t K = idx.pair_a(b) == I ? idx.pair_b(b) : idx.pair_a(b);
              bool side = false;
              for (std::size_t c : jk)
                side = side || (idx.pair_a(c) == std::min(J, K) && idx.pair_b(c) == std::max(J, K));
              if (!side || (cat[I].dot(cat[J].cross(cat[K])) > 0) != (hand > 0)) continue;
              // A fourth star.
              for (std::size_t r = 0; r < n; ++r) {
                if (r == i || r == j || r == k) continue;
                for (std::size_t R = 0; R < cat.size(); ++R)
                  if (std::fabs(angle(cat[R], cat[I]) - angle(obs[r], obs[i])) < tol &&
                      std::fabs(angle(cat[R], cat[J]) - angle(obs[r], obs[j])) < tol &&
                      std::fabs(angle(cat[R], cat[K]) - angle(obs[r], obs[k])) < tol) {
                    const auto s = analysis::solve_attitude({obs[i], obs[j], obs[k], obs[r]},
                                                            {cat[I], cat[J], cat[K], cat[R]},
                                                            std::vector<double>(4, kArcsec));
                    A = s.rotation;
                    return s.ok;
                  }
              }
            }
          }
      }
  return false;
}

std::string verdict(bool pass, const std::string& what) { return what + (pass ? ": PASS" : ": MISS"); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_attitude: star identification, attitude and the attitude Monte Carlo"};
  int frames = 200, attitudes = 1000, file_frames = 50;
  bool skip_long = false;
  app.add_option("--frames", frames, "frames of case (a)");
  app.add_option("--attitudes", attitudes, "attitudes of case (b)");
  app.add_option("--file-frames", file_frames, "frames of case (b)'s file pipeline");
  app.add_flag("--skip-long", skip_long, "skip case (b)");
  CLI11_PARSE(app, argc, argv);
  {
    std::ifstream la("/proc/loadavg");
    std::string l;
    std::getline(la, l);
    std::printf("bench_attitude: load %s\n", l.c_str());
  }
  // (a) The BSC to V 6 seen by an 18 x 18 deg camera at random attitudes.
  const sky::Catalogue bsc = sky::read_bsc(sky::kXplanetBsc).brighter_than(6.0);
  std::vector<Vector3d> dirs;
  for (const auto& s : bsc.stars) {
    const double ra = s.ra_deg * kDeg, dec = s.dec_deg * kDeg;
    dirs.emplace_back(std::cos(dec) * std::cos(ra), std::cos(dec) * std::sin(ra), std::sin(dec));
  }
  const auto t_index = Clock::now();
  const analysis::StarCatalogIndex index(dirs, 25.5);
  const double index_s = seconds(t_index);
  const double t9 = std::tan(9 * kDeg), noise = 0.05 / 6465.3;  // 0.05 px at f = 6465 px
  std::vector<double> t_ss, t_ref;
  int ok = 0, ok_ref = 0, ref_frames = std::min(frames, 20);
  for (int k = 0; k < frames; ++k) {
    CounterRng r(11, Stream::User, 4, std::uint64_t(k));
    const Matrix3d A = random_rotation(r);
    std::vector<Vector3d> obs;
    for (const auto& d : dirs) {
      const Vector3d b = A * d;
      if (b.z() > 0 && std::fabs(b.x() / b.z()) < t9 && std::fabs(b.y() / b.z()) < t9) {
        const Vector3d e1 = b.unitOrthogonal(), e2 = b.cross(e1);
        obs.push_back((b + noise * r.normal() * e1 + noise * r.normal() * e2).normalized());
      }
    }
    const std::vector<double> sig(obs.size(), noise);
    const auto t0 = Clock::now();
    const analysis::Identification id = analysis::identify_lost_in_space(obs, sig, index);
    t_ss.push_back(seconds(t0));
    ok += id.ok && analysis::attitude_error(id.attitude.rotation, A).norm() < 10 * kArcsec;
    if (k < ref_frames) {
      Matrix3d B;
      const auto t1 = Clock::now();
      const bool found = plain_identify(obs, index, 10 * kArcsec, B);
      t_ref.push_back(seconds(t1));
      ok_ref += found && analysis::attitude_error(B, A).norm() < 60 * kArcsec;
    }
  }
  const double ms = 1e3 * median_of(t_ss), ms_ref = 1e3 * median_of(t_ref);
  std::printf("  catalogue: %zu stars to V 6, %zu pairs within 25.5 deg, index built in %.3f s\n", dirs.size(),
              index.pairs(), index_s);
  std::printf("  (a) identification + attitude per frame      starsim %8.3f ms (%d/%d right)   plain scan %8.2f ms "
              "(%d/%d)   ratio %6.1f   %s\n",
              ms, ok, frames, ms_ref, ok_ref, ref_frames, ms > 0 ? ms_ref / ms : 0.0, verdict(ms <= 5.0, "<= 5 ms").c_str());
  if (skip_long) return 0;

  // (b) The Monte Carlo, whole process, against the file pipeline per frame.
  const fs::path work = fs::temp_directory_path() / ("bench_attitude_" + std::to_string(::getpid()));
  fs::create_directories(work);
  const std::string cli = STARSIM_CLI;
  const double mc = run(cli + " attitude -q --force --attitudes " + std::to_string(attitudes) + " --out " +
                        (work / "mc").string());
  const double map = run(cli + " starmap -q --random --format fits --frames " + std::to_string(file_frames) +
                         " --set starmap.quicklook=false --set starmap.regions=false --out " + (work / "map").string() +
                         " < /dev/null");
  std::string files;
  for (int k = 0; k < file_frames; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "/frame_%04d.fits", k);
    files += " " + (work / "map").string() + name;
  }
  const double ext = run(cli + " extract -q --out " + (work / "ext").string() + files);
  const double per_mc = mc / attitudes, per_file = (map + ext) / file_frames;
  std::printf("  (b) Monte Carlo, %d attitudes, whole process  starsim %8.1f s (%.1f ms per attitude)   files: starmap + "
              "extract %.1f ms per frame   ratio %5.2f   %s\n",
              attitudes, mc, 1e3 * per_mc, 1e3 * per_file, per_mc > 0 ? per_file / per_mc : 0.0,
              verdict(mc * 1000.0 / attitudes <= 60.0, "<= 60 s per 1000").c_str());
  std::error_code ec;
  fs::remove_all(work, ec);
  return 0;
}
