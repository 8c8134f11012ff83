#pragma once
// Star identification: which catalogue star each observed direction is.
//
// Lost in space: the pyramid method (Mortari, Samaan, Bruccoleri & Junkins
// 2004, Navigation 51, 171). The catalogue's star pairs up to the field's
// diagonal, sorted by the cosine of their separation, are searched with a
// k-vector (Mortari & Neta 2000: a line through the sorted values gives the
// index range of any interval in O(1)). Observed triples (i, j, k) are tried
// in the pyramid's order (spreading the stars used first, so that one false
// star does not stall it); a triple is a catalogue triangle when each of its
// three separations matches a catalogue pair within `tolerance`, the three
// pairs close on three stars, and the triangle has the same handedness
// (sign of b_i . (b_j x b_k)); it is accepted when it is the only such
// triangle and a fourth observed star matches one catalogue star at all three
// separations. From the four, the attitude (attitude_solve.h); then every
// observed star is matched to the nearest catalogue star within
// `match_radius`, and the attitude is solved again from all matches.
//
// Tracking: given a prior attitude, each observed star is matched to the
// nearest catalogue star within `prior_radius` of where the prior puts it
// (mutual nearest neighbours only), the attitude solved, and the stars
// matched again within `match_radius`.
//
//   parameter             unit    default  meaning
//   tolerance_arcsec      arcsec  10       pair separations match within this (about 4 sigma of
//                                          the centroid error times sqrt 2, plus catalogue and
//                                          aberration differences across the field)
//   match_radius_arcsec   arcsec  20       final association given the attitude
//   max_stars             1       12       brightest observed stars tried (lost in space)
//   min_matches           1       4        fewer matches: not identified
//   prior_radius_arcsec   arcsec  600      tracking: how far the prior may be off
// The catalogue index:
//   max_separation_deg    deg     -        pairs up to this (the field's diagonal; > 0, <= 90)
#include <cstdint>
#include <vector>

#include <Eigen/Dense>

#include "starsim/analysis/attitude_solve.h"

namespace starsim::analysis {

struct StarIdParams {
  double tolerance_arcsec = 10.0;
  double match_radius_arcsec = 20.0;
  int max_stars = 12;
  int min_matches = 4;
  double prior_radius_arcsec = 600.0;
  void validate() const;  // throws ParamError naming the field
};

// The catalogue (unit vectors, reference frame) and its pairs up to
// max_separation_deg, with their k-vector. Immutable; shared by threads.
class StarCatalogIndex {
 public:
  // Throws ParamError("max_separation_deg") out of (0, 90], std::invalid_argument
  // for more than 2^31 pairs (a catalogue too deep for the field).
  StarCatalogIndex(std::vector<Eigen::Vector3d> directions, double max_separation_deg);

  const std::vector<Eigen::Vector3d>& directions() const { return dir_; }
  std::size_t pairs() const { return cos_.size(); }
  double max_separation_deg() const { return max_sep_deg_; }
  // Indices [lo, hi) into the sorted pairs whose cosine lies in [c_lo, c_hi] (k-vector).
  void pair_range(double c_lo, double c_hi, std::size_t& lo, std::size_t& hi) const;
  std::uint32_t pair_a(std::size_t k) const { return a_[k]; }
  std::uint32_t pair_b(std::size_t k) const { return b_[k]; }
  double pair_cos(std::size_t k) const { return cos_[k]; }
  // Catalogue stars within `radius_deg` of a reference-frame direction.
  std::vector<int> cone(const Eigen::Vector3d& centre, double radius_deg) const;

 private:
  std::vector<Eigen::Vector3d> dir_;
  double max_sep_deg_ = 0;
  std::vector<double> cos_;              // ascending
  std::vector<std::uint32_t> a_, b_;     // the pair's stars
  std::vector<std::uint32_t> kvec_;      // k-vector: kvec_[i] = pairs with cos <= q + m i
  double m_ = 0, q_ = 0;
  std::vector<int> by_dec_;              // star indices by declination (z), for cone()
  std::vector<double> dec_z_;            // their z, ascending
};

struct Identification {
  bool ok = false;
  std::vector<int> catalogue;   // per observed star: its catalogue index, or -1
  int matched = 0;
  AttitudeSolution attitude;    // from all matches (reference -> camera)
  int triangles_tried = 0;      // lost in space: observed triples examined
};

// Lost in space. `observed`: camera-frame unit vectors, brightest first;
// `sigma_rad`: their 1-sigma angular errors (weights of the attitude).
Identification identify_lost_in_space(const std::vector<Eigen::Vector3d>& observed,
                                      const std::vector<double>& sigma_rad, const StarCatalogIndex& index,
                                      const StarIdParams& p = {});

// Tracking from `prior` (reference -> camera).
Identification identify_tracking(const std::vector<Eigen::Vector3d>& observed, const std::vector<double>& sigma_rad,
                                 const StarCatalogIndex& index, const Eigen::Matrix3d& prior,
                                 const StarIdParams& p = {});

}  // namespace starsim::analysis
