#pragma once
// RadialPsf: base of radially symmetric PSFs (Airy, defocus, polychromatic).
// A model supplies its radial profile p(r) (1/px^2), encircled energy
// EE(r) = integral_0^r 2 pi r' p(r') dr', a radial length scale and a cap for
// radius(). This base integrates over any rectangle exactly up to 1-D
// quadrature, even when the core is far narrower than a pixel:
//
//   integral_rect p = integral_0^inf p(r) r Theta(r) dr            (polar coordinates)
//
// with Theta(r) the angle of the circle of radius r lying inside the rectangle.
// Per axis quadrant Theta(r) = hi(r) - lo(r), each bound a fixed branch
// (acos(a/r), asin(b/r) or a constant) between kinks at the edge and corner
// distances, so [r_min, r_max] is split at the kinks and Theta evaluated with
// one atan2 per node. The bounds have square-root branch points at r = a or b,
// at or before a piece's start; the nearest one s is removed by r = s + u^2 on
// the piece's first sub-interval.
// Accuracy knob (QuadratureParams): each piece is cut into
// max(subdivisions, ceil(length * subdivisions / (2 radial_scale_px()))) equal
// sub-intervals of `order` Gauss-Legendre nodes (default {8, 2}: one 8-node
// interval per radial scale, e.g. per Airy ring).
#include <functional>
#include <vector>

#include "starsim/optics/psf.h"

namespace starsim::optics {

class RadialPsf : public Psf {
 public:
  // Surface density (1/px^2) at distance r_px from the centre.
  virtual double profile(double r_px) const = 0;
  // Flux fraction inside the circle of radius r_px.
  virtual double encircled_energy(double r_px) const = 0;
  // Length (px) over which profile() changes appreciably (Gaussian core sigma,
  // Airy ring spacing); sets the radial quadrature step.
  virtual double radial_scale_px() const = 0;
  // radius() never exceeds this (documented per model).
  virtual double max_radius_px() const = 0;

  double density(double dx, double dy) const final;
  double integrate(const Rect& r) const override;
  // Smallest R (<= max_radius_px()) with 1 - EE(R) <= eps (the square of
  // half-width R contains the circle, so at most eps falls outside it).
  double radius(double eps) const override;
  // Radius enclosing `fraction` of the flux (e.g. 0.5: half-light radius).
  double radius_enclosing(double fraction) const;

 protected:
  using Psf::Psf;
};

// What building a profile table costs, known before it is built (so absurd
// parameters are refused instead of exhausting memory or time).
struct TableCost {
  double nodes = 0;        // tabulated samples
  double evaluations = 0;  // evaluations of the underlying profile / integrand
  double bytes() const { return 16.0 * nodes; }  // value + cumulative flux per node
  TableCost& operator+=(const TableCost& o) {
    nodes += o.nodes;
    evaluations += o.evaluations;
    return *this;
  }
};

// Radial profile sampled on r_i = start + i * step (i = 0..n), interpolated
// with the 6-point (quintic) Lagrange rule (error O(step^6); stencil nodes
// below r = 0 use the profile's even symmetry), zero outside [start, end()).
// encircled() integrates the interpolant exactly from start (4-point
// Gauss-Legendre per interval, exact for its degree-6 integrand).
class RadialTable {
 public:
  RadialTable() = default;
  RadialTable(double start_px, double step_px, double end_px, const std::function<double(double)>& f);

  double value(double r_px) const;
  // integral_start^r 2 pi r' value(r') dr'
  double encircled(double r_px) const;
  double start() const { return r0_; }
  double end() const { return end_; }
  double step() const { return h_; }
  std::size_t nodes() const { return v_.size(); }
  void scale(double factor);

 private:
  double r0_ = 0.0, h_ = 1.0, end_ = 0.0;
  std::vector<double> v_;    // v_[i] = f(|start + (i - 2) h|), i = 0..n+5 (two below, three beyond)
  std::vector<double> cum_;  // cum_[i] = encircled(start + i h)
  double interpolate(std::size_t i, double t) const;         // at r = start + (i + t) h
  double interval_integral(std::size_t i, double t1) const;  // over [start + i h, start + (i + t1) h]
};

}  // namespace starsim::optics
