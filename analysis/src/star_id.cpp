// Star identification (star_id.h): the pyramid method with a k-vector, and tracking.
#include "starsim/analysis/star_id.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

#include "starsim/core/error.h"

namespace starsim::analysis {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kArcsec = kDeg / 3600.0;

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));  // exact at small angles, unlike acos
}
}  // namespace

void StarIdParams::validate() const {
  require(std::isfinite(tolerance_arcsec) && tolerance_arcsec > 0 && tolerance_arcsec <= 3600, "tolerance_arcsec",
          "must be in (0, 3600]");
  require(std::isfinite(match_radius_arcsec) && match_radius_arcsec > 0 && match_radius_arcsec <= 3600,
          "match_radius_arcsec", "must be in (0, 3600]");
  require(max_stars >= 3 && max_stars <= 100, "max_stars", "must be in 3..100");
  require(min_matches >= 3 && min_matches <= 100, "min_matches", "must be in 3..100");
  require(std::isfinite(prior_radius_arcsec) && prior_radius_arcsec > 0 && prior_radius_arcsec <= 36000,
          "prior_radius_arcsec", "must be in (0, 36000]");
}

StarCatalogIndex::StarCatalogIndex(std::vector<Eigen::Vector3d> directions, double max_separation_deg)
    : dir_(std::move(directions)), max_sep_deg_(max_separation_deg) {
  require(std::isfinite(max_separation_deg) && max_separation_deg > 0 && max_separation_deg <= 90,
          "max_separation_deg", "must be in (0, 90]");
  for (auto& d : dir_) d.normalize();
  const std::size_t n = dir_.size();
  by_dec_.resize(n);
  for (std::size_t i = 0; i < n; ++i) by_dec_[i] = int(i);
  std::sort(by_dec_.begin(), by_dec_.end(), [&](int a, int b) {
    return dir_[std::size_t(a)].z() != dir_[std::size_t(b)].z() ? dir_[std::size_t(a)].z() < dir_[std::size_t(b)].z()
                                                                   : a < b;
  });
  dec_z_.resize(n);
  for (std::size_t i = 0; i < n; ++i) dec_z_[i] = dir_[std::size_t(by_dec_[i])].z();

  // Pairs within the maximum separation: stars by declination, each against
  // those at most max_sep further north.
  const double cmin = std::cos(max_separation_deg * kDeg);
  std::vector<double> dec(n);
  for (std::size_t i = 0; i < n; ++i) dec[i] = std::asin(std::clamp(dec_z_[i], -1.0, 1.0));
  struct Pair {
    double c;
    std::uint32_t a, b;
  };
  std::vector<Pair> pairs;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n && dec[j] - dec[i] <= max_separation_deg * kDeg; ++j) {
      const int a = by_dec_[i], b = by_dec_[j];
      const double c = dir_[std::size_t(a)].dot(dir_[std::size_t(b)]);
      if (c < cmin) continue;
      if (pairs.size() >= (std::size_t(1) << 31))
        throw std::invalid_argument("StarCatalogIndex: more than 2^31 star pairs (a catalogue too deep for the field)");
      pairs.push_back({c, std::uint32_t(std::min(a, b)), std::uint32_t(std::max(a, b))});
    }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& x, const Pair& y) {
    return x.c != y.c ? x.c < y.c : (x.a != y.a ? x.a < y.a : x.b < y.b);
  });
  const std::size_t np = pairs.size();
  cos_.resize(np);
  a_.resize(np);
  b_.resize(np);
  for (std::size_t k = 0; k < np; ++k) {
    cos_[k] = pairs[k].c;
    a_[k] = pairs[k].a;
    b_[k] = pairs[k].b;
  }
  // k-vector (Mortari & Neta 2000): z(i) = m i + q spans [ymin - xi, ymax + xi].
  if (np >= 2) {
    const double ymin = cos_.front(), ymax = cos_.back(), xi = 1e-12 * std::max(std::fabs(ymin), std::fabs(ymax));
    m_ = (ymax - ymin + 2 * xi) / double(np - 1);
    q_ = ymin - xi;
    kvec_.resize(np);
    std::size_t j = 0;
    for (std::size_t i = 0; i < np; ++i) {
      const double z = q_ + m_ * double(i);
      while (j < np && cos_[j] <= z) ++j;
      kvec_[i] = std::uint32_t(j);
    }
  }
}

void StarCatalogIndex::pair_range(double c_lo, double c_hi, std::size_t& lo, std::size_t& hi) const {
  const std::size_t np = cos_.size();
  lo = hi = 0;
  if (np == 0 || c_hi < c_lo) return;
  std::size_t start = 0, end = np;
  if (np >= 2 && m_ > 0) {
    const double jb = std::floor((c_lo - q_) / m_) - 1, jt = std::ceil((c_hi - q_) / m_);
    // Every pair with cos >= c_lo lies at or after kvec_[jb] (those before are <= z(jb) < c_lo), and
    // every pair with cos <= c_hi before kvec_[jt] (z(jt) >= c_hi).
    start = jb < 0 ? 0 : jb >= double(np) ? np : kvec_[std::size_t(jb)];
    end = jt < 0 ? 0 : jt >= double(np) ? np : kvec_[std::size_t(jt)];
  }
  if (end < start) end = start;
  // The few candidates at the two ends of the k-vector's range are trimmed exactly.
  lo = std::size_t(std::lower_bound(cos_.begin() + std::ptrdiff_t(start), cos_.begin() + std::ptrdiff_t(end), c_lo) -
                   cos_.begin());
  hi = std::size_t(std::upper_bound(cos_.begin() + std::ptrdiff_t(lo), cos_.begin() + std::ptrdiff_t(end), c_hi) -
                   cos_.begin());
}

std::vector<int> StarCatalogIndex::cone(const Eigen::Vector3d& centre, double radius_deg) const {
  const Eigen::Vector3d c = centre.normalized();
  const double r = radius_deg * kDeg, cr = std::cos(r);
  const double dec = std::asin(std::clamp(c.z(), -1.0, 1.0));
  const double zlo = std::sin(std::max(dec - r, -std::numbers::pi / 2)), zhi = std::sin(std::min(dec + r, std::numbers::pi / 2));
  const auto b = std::lower_bound(dec_z_.begin(), dec_z_.end(), zlo), e = std::upper_bound(dec_z_.begin(), dec_z_.end(), zhi);
  std::vector<int> out;
  for (auto it = b; it != e; ++it) {
    const int i = by_dec_[std::size_t(it - dec_z_.begin())];
    if (dir_[std::size_t(i)].dot(c) >= cr) out.push_back(i);
  }
  std::sort(out.begin(), out.end());
  return out;
}

namespace {

// Matches every observed star to the nearest catalogue star (among `near`)
// within `radius` of where `A` puts it, each catalogue star to one observed
// star (the closer), and solves the attitude from the matches.
Identification associate(const std::vector<Eigen::Vector3d>& obs, const std::vector<double>& sigma,
                         const StarCatalogIndex& index, const std::vector<int>& near, const Eigen::Matrix3d& A,
                         double radius_rad, int min_matches) {
  Identification id;
  id.catalogue.assign(obs.size(), -1);
  std::vector<double> dist(obs.size(), std::numeric_limits<double>::infinity());
  std::vector<Eigen::Vector3d> pred(near.size());
  for (std::size_t k = 0; k < near.size(); ++k) pred[k] = A * index.directions()[std::size_t(near[k])];
  std::unordered_map<int, std::size_t> taken;  // catalogue star -> observed star
  for (std::size_t m = 0; m < obs.size(); ++m) {
    int best = -1;
    double bd = radius_rad;
    for (std::size_t k = 0; k < near.size(); ++k) {
      const double d = angle_between(obs[m], pred[k]);
      if (d < bd) {
        bd = d;
        best = near[k];
      }
    }
    if (best < 0) continue;
    const auto it = taken.find(best);
    if (it != taken.end()) {
      if (dist[it->second] <= bd) continue;
      id.catalogue[it->second] = -1;
    }
    taken[best] = m;
    id.catalogue[m] = best;
    dist[m] = bd;
  }
  std::vector<Eigen::Vector3d> b, r;
  std::vector<double> s;
  for (std::size_t m = 0; m < obs.size(); ++m)
    if (id.catalogue[m] >= 0) {
      b.push_back(obs[m]);
      r.push_back(index.directions()[std::size_t(id.catalogue[m])]);
      s.push_back(sigma[m]);
    }
  id.matched = int(b.size());
  if (id.matched >= 2) id.attitude = solve_attitude(b, r, s);
  id.ok = id.matched >= min_matches && id.attitude.ok;
  return id;
}

// Associate, re-solve, associate again (the second pass with the refined attitude).
Identification refine(const std::vector<Eigen::Vector3d>& obs, const std::vector<double>& sigma,
                      const StarCatalogIndex& index, Eigen::Matrix3d A, double first_radius, const StarIdParams& p) {
  const double fov = index.max_separation_deg() / 2 + first_radius / kDeg;
  const std::vector<int> near = index.cone(A.transpose() * Eigen::Vector3d::UnitZ(), fov);
  Identification id = associate(obs, sigma, index, near, A, first_radius, p.min_matches);
  for (int pass = 0; pass < 2 && id.attitude.ok; ++pass)
    id = associate(obs, sigma, index, near, id.attitude.rotation, p.match_radius_arcsec * kArcsec, p.min_matches);
  return id;
}

}  // namespace

Identification identify_lost_in_space(const std::vector<Eigen::Vector3d>& observed, const std::vector<double>& sigma_rad,
                                      const StarCatalogIndex& index, const StarIdParams& p) {
  p.validate();
  if (observed.size() != sigma_rad.size())
    throw std::invalid_argument("identify_lost_in_space: observed and sigma_rad differ in length");
  Identification fail;
  fail.catalogue.assign(observed.size(), -1);
  std::vector<Eigen::Vector3d> obs(observed.size());
  for (std::size_t i = 0; i < obs.size(); ++i) obs[i] = observed[i].normalized();
  const int n = int(std::min<std::size_t>(obs.size(), std::size_t(p.max_stars)));
  if (n < 3) return fail;
  const double tol = p.tolerance_arcsec * kArcsec, max_sep = index.max_separation_deg() * kDeg;
  const auto& cat = index.directions();

  // Candidate catalogue pairs of each observed pair (computed once).
  const std::size_t nn = static_cast<std::size_t>(n);
  std::vector<std::vector<std::size_t>> cand_lo(nn, std::vector<std::size_t>(nn)), cand_hi = cand_lo;
  std::vector<std::vector<double>> theta(nn, std::vector<double>(nn));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      if (i == j) continue;
      const double t = angle_between(obs[std::size_t(i)], obs[std::size_t(j)]);
      theta[std::size_t(i)][std::size_t(j)] = t;
      std::size_t lo = 0, hi = 0;
      if (t - tol <= max_sep) index.pair_range(std::cos(std::min(t + tol, std::numbers::pi)), std::cos(std::max(t - tol, 0.0)), lo, hi);
      cand_lo[std::size_t(i)][std::size_t(j)] = lo;
      cand_hi[std::size_t(i)][std::size_t(j)] = hi;
    }
  auto matches = [&](int I, int R, int i, int r) {  // catalogue pair (I, R) has observed pair (i, r)'s separation
    return std::fabs(angle_between(cat[std::size_t(I)], cat[std::size_t(R)]) - theta[std::size_t(i)][std::size_t(r)]) <= tol;
  };

  Identification best;
  int tried = 0;
  // The pyramid's order (Mortari et al. 2004, sec. 4): j = i + dj, k = j + dk.
  for (int dj = 1; dj <= n - 2; ++dj)
    for (int dk = 1; dk <= n - dj - 1; ++dk)
      for (int i = 0; i + dj + dk < n; ++i) {
        const int j = i + dj, k = j + dk;
        ++tried;
        const std::size_t ij_lo = cand_lo[std::size_t(i)][std::size_t(j)], ij_hi = cand_hi[std::size_t(i)][std::size_t(j)];
        const std::size_t ik_lo = cand_lo[std::size_t(i)][std::size_t(k)], ik_hi = cand_hi[std::size_t(i)][std::size_t(k)];
        const std::size_t jk_lo = cand_lo[std::size_t(j)][std::size_t(k)], jk_hi = cand_hi[std::size_t(j)][std::size_t(k)];
        if (ij_lo == ij_hi || ik_lo == ik_hi || jk_lo == jk_hi) continue;
        std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> partners_ik;
        for (std::size_t q = ik_lo; q < ik_hi; ++q) {
          partners_ik[index.pair_a(q)].push_back(index.pair_b(q));
          partners_ik[index.pair_b(q)].push_back(index.pair_a(q));
        }
        std::unordered_set<std::uint64_t> jk;
        for (std::size_t q = jk_lo; q < jk_hi; ++q) jk.insert((std::uint64_t(index.pair_a(q)) << 32) | index.pair_b(q));
        auto key = [](std::uint32_t a, std::uint32_t b) {
          return a < b ? (std::uint64_t(a) << 32) | b : (std::uint64_t(b) << 32) | a;
        };
        const double hand = obs[std::size_t(i)].dot(obs[std::size_t(j)].cross(obs[std::size_t(k)]));
        std::vector<std::array<std::uint32_t, 3>> tri;
        for (std::size_t q = ij_lo; q < ij_hi && tri.size() <= 16; ++q)
          for (int o = 0; o < 2; ++o) {
            const std::uint32_t I = o ? index.pair_b(q) : index.pair_a(q), J = o ? index.pair_a(q) : index.pair_b(q);
            const auto it = partners_ik.find(I);
            if (it == partners_ik.end()) continue;
            for (std::uint32_t K : it->second) {
              if (K == J || !jk.count(key(J, K))) continue;
              const double h = cat[I].dot(cat[J].cross(cat[K]));
              if ((h > 0) == (hand > 0)) tri.push_back({I, J, K});
            }
          }
        if (tri.empty() || tri.size() > 16) continue;
        // The fourth star: the first other observed star that confirms exactly one triangle.
        int confirmed = -1, with_r = -1, R_star = -1;
        bool ambiguous = false;
        for (int r = 0; r < int(obs.size()) && confirmed < 0 && !ambiguous; ++r) {
          if (r == i || r == j || r == k) continue;
          if (r >= n) break;  // only the brightest stars have candidate ranges
          int hits = 0, which = -1, R_hit = -1;
          for (std::size_t t = 0; t < tri.size(); ++t) {
            const auto [I, J, K] = tri[t];
            const std::size_t lo = cand_lo[std::size_t(i)][std::size_t(r)], hi = cand_hi[std::size_t(i)][std::size_t(r)];
            for (std::size_t q = lo; q < hi; ++q) {
              const std::uint32_t a = index.pair_a(q), b = index.pair_b(q);
              if (a != I && b != I) continue;
              const int R = int(a == I ? b : a);
              if (R == int(J) || R == int(K) || !matches(int(J), R, j, r) || !matches(int(K), R, k, r)) continue;
              ++hits;
              which = int(t);
              R_hit = R;
            }
          }
          if (hits == 1) {
            confirmed = which;
            with_r = r;
            R_star = R_hit;
          }
        }
        if (confirmed < 0) continue;
        const auto [I, J, K] = tri[std::size_t(confirmed)];
        const std::vector<Eigen::Vector3d> b = {obs[std::size_t(i)], obs[std::size_t(j)], obs[std::size_t(k)],
                                                obs[std::size_t(with_r)]};
        const std::vector<Eigen::Vector3d> rr = {cat[I], cat[J], cat[K], cat[std::size_t(R_star)]};
        const std::vector<double> s = {sigma_rad[std::size_t(i)], sigma_rad[std::size_t(j)], sigma_rad[std::size_t(k)],
                                       sigma_rad[std::size_t(with_r)]};
        const AttitudeSolution a4 = solve_attitude(b, rr, s);
        if (!a4.ok) continue;
        best = refine(obs, sigma_rad, index, a4.rotation, 2 * p.match_radius_arcsec * kArcsec, p);
        best.triangles_tried = tried;
        if (best.ok) return best;
      }
  fail.triangles_tried = tried;
  return fail;
}

Identification identify_tracking(const std::vector<Eigen::Vector3d>& observed, const std::vector<double>& sigma_rad,
                                 const StarCatalogIndex& index, const Eigen::Matrix3d& prior, const StarIdParams& p) {
  p.validate();
  if (observed.size() != sigma_rad.size())
    throw std::invalid_argument("identify_tracking: observed and sigma_rad differ in length");
  std::vector<Eigen::Vector3d> obs(observed.size());
  for (std::size_t i = 0; i < obs.size(); ++i) obs[i] = observed[i].normalized();
  // Mutual nearest neighbours within the prior's radius, then refine.
  const double radius = p.prior_radius_arcsec * kArcsec;
  const std::vector<int> near = index.cone(prior.transpose() * Eigen::Vector3d::UnitZ(),
                                           index.max_separation_deg() / 2 + radius / kDeg);
  std::vector<Eigen::Vector3d> pred(near.size());
  for (std::size_t k = 0; k < near.size(); ++k) pred[k] = prior * index.directions()[std::size_t(near[k])];
  std::vector<int> nearest_cat(obs.size(), -1);
  for (std::size_t m = 0; m < obs.size(); ++m) {
    double bd = radius;
    for (std::size_t k = 0; k < near.size(); ++k) {
      const double d = angle_between(obs[m], pred[k]);
      if (d < bd) bd = d, nearest_cat[m] = int(k);
    }
  }
  std::vector<Eigen::Vector3d> b, r;
  std::vector<double> s;
  for (std::size_t m = 0; m < obs.size(); ++m) {
    const int k = nearest_cat[m];
    if (k < 0) continue;
    // Mutual: no other observed star is nearer to this catalogue star.
    const double d = angle_between(obs[m], pred[std::size_t(k)]);
    bool mutual = true;
    for (std::size_t o = 0; o < obs.size() && mutual; ++o)
      mutual = o == m || angle_between(obs[o], pred[std::size_t(k)]) >= d;
    if (!mutual) continue;
    b.push_back(obs[m]);
    r.push_back(index.directions()[std::size_t(near[std::size_t(k)])]);
    s.push_back(sigma_rad[m]);
  }
  Identification fail;
  fail.catalogue.assign(obs.size(), -1);
  if (int(b.size()) < p.min_matches) return fail;
  const AttitudeSolution a = solve_attitude(b, r, s);
  if (!a.ok) return fail;
  return refine(obs, sigma_rad, index, a.rotation, p.match_radius_arcsec * kArcsec, p);
}

}  // namespace starsim::analysis
