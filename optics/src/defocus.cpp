// DefocusPsf (parameter table and equations in defocus.h).
#include "starsim/optics/defocus.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "starsim/core/error.h"
#include "starsim/optics/quadrature.h"

namespace starsim::optics {
namespace {

// Circular Gaussian as a radial core: p = exp(-r^2/(2 s^2)) / (2 pi s^2), EE = 1 - exp(-r^2/(2 s^2)).
class RadialGaussian final : public RadialPsf {
 public:
  RadialGaussian(double sigma, QuadratureParams q) : RadialPsf(q), s_(sigma) {}
  double profile(double r) const override {
    return std::exp(-0.5 * r * r / (s_ * s_)) / (2.0 * std::numbers::pi * s_ * s_);
  }
  double encircled_energy(double r) const override { return -std::expm1(-0.5 * r * r / (s_ * s_)); }
  double radial_scale_px() const override { return s_; }
  double max_radius_px() const override { return 12.0 * s_; }  // 1 - EE = exp(-72)

 private:
  double s_;
};

std::shared_ptr<const RadialPsf> gaussian_core(const GaussianParams& g, QuadratureParams q) {
  g.validate();
  require(g.sigma_y_px == g.sigma_x_px, "sigma_y_px", "a defocus core must be circular (sigma_y_px == sigma_x_px)");
  return std::make_shared<RadialGaussian>(g.sigma_x_px, q);
}

}  // namespace

void DefocusParams::validate() const {
  require(std::isfinite(blur_diameter_px) && blur_diameter_px >= 0, "blur_diameter_px",
          "must be a non-negative number");
}

void DefocusNumerics::validate() const {
  quadrature.validate();
  require(table_samples_per_scale >= 2 && table_samples_per_scale <= 4096, "table_samples_per_scale",
          "must be in 2..4096");
}

DefocusPsf::DefocusPsf(const DefocusParams& p, const GaussianParams& core, const DefocusNumerics& n)
    : DefocusPsf(p, gaussian_core(core, n.quadrature), n) {}

DefocusPsf::DefocusPsf(const DefocusParams& p, const AiryParams& core, const DefocusNumerics& n)
    : DefocusPsf(p, std::make_shared<AiryPsf>(core, n.quadrature), n) {}

DefocusPsf::DefocusPsf(const DefocusParams& p, std::shared_ptr<const RadialPsf> core, const DefocusNumerics& n)
    : RadialPsf(n.quadrature), p_(p), core_(std::move(core)) {
  p_.validate();
  n.validate();
  require(core_ != nullptr, "core", "a defocus PSF needs a core PSF");
  const RadialPsf& c = *core_;
  const double R = blur_radius_px(), scale = c.radial_scale_px();
  const int order = quad_.order, sub = quad_.subdivisions;
  const double hmax = 2.0 * scale / sub;
  auto conv = [&](double r) {
    if (R == 0.0) return c.profile(r);
    double inner = c.encircled_energy(std::max(0.0, R - r));
    const double lo = std::abs(R - r), hi = R + r;
    if (r > 0.0 && hi > lo) {
      const int m = std::max(sub, int(std::ceil((hi - lo) / hmax)));
      inner += integrate_gl_sqrt_ends(
          [&](double s) {
            const double cs = std::clamp((r * r + s * s - R * R) / (2.0 * r * s), -1.0, 1.0);
            return c.profile(s) * s * 2.0 * std::acos(cs);
          },
          lo, hi, order, m);
    }
    return inner / (std::numbers::pi * R * R);
  };
  const double end = R + std::numbers::sqrt2 * c.max_radius_px() + 1.0;
  const double h = scale / n.table_samples_per_scale;
  const double split = std::min(end, R + std::max(4.0, 32.0 * scale));
  near_ = RadialTable(0.0, h, split, conv);
  if (near_.end() < end) far_ = RadialTable(near_.end(), 2.0 * h, end, conv);
  table_end_ = std::max(near_.end(), far_.end());
  const double tail = tail_flux(table_end_);
  const double table_flux = near_.encircled(near_.end()) + far_.encircled(far_.end());
  raw_flux_ = table_flux + tail;
  // Unit flux: with a tail (Airy-like core), the tabulated part is kept as computed
  // and the tail beyond the table carries the remainder 1 - table_flux (its estimate
  // is only good to the core's ring ripple); without one, the table is rescaled.
  if (tail > 1e-9 && table_flux < 1.0) {
    tail_scale_ = (1.0 - table_flux) / tail;
  } else {
    near_.scale(1.0 / table_flux);
    far_.scale(1.0 / table_flux);
    tail_scale_ = 0.0;
  }
}

TableCost DefocusPsf::table_cost(const DefocusParams& p, double scale, double cap, const DefocusNumerics& n) {
  // The constructor's tables: step h to `split`, 2h to `end`; a node at r costs
  // `order` evaluations on each of max(sub, 2 min(R, r) / hmax) sub-intervals.
  const double R = 0.5 * p.blur_diameter_px, h = scale / n.table_samples_per_scale;
  const double end = R + std::numbers::sqrt2 * cap + 1.0, split = std::min(end, R + std::max(4.0, 32.0 * scale));
  const double order = n.quadrature.order, sub = n.quadrature.subdivisions, hmax = 2.0 * scale / sub;
  auto per_node = [&](double r) { return R == 0.0 ? 1.0 : order * std::max(sub, std::ceil(2.0 * std::min(R, r) / hmax)); };
  TableCost c;
  auto add = [&](double a, double b, double step) {  // midpoint sum of per_node over [a, b)
    if (!(b > a)) return;
    const double nodes = std::ceil((b - a) / step) + 6.0;
    constexpr int kPieces = 256;
    double evals = 0.0;
    for (int k = 0; k < kPieces; ++k) evals += per_node(a + (k + 0.5) * (b - a) / kPieces);
    c.nodes += nodes;
    c.evaluations += evals / kPieces * nodes;
  };
  add(0.0, split, h);
  add(split, end, 2.0 * h);
  return c;
}

TableCost DefocusPsf::table_cost(const DefocusParams& p, const GaussianParams& core, const DefocusNumerics& n) {
  p.validate();
  n.validate();
  const auto c = gaussian_core(core, n.quadrature);
  return table_cost(p, c->radial_scale_px(), c->max_radius_px(), n);
}

TableCost DefocusPsf::table_cost(const DefocusParams& p, const AiryParams& core, const DefocusNumerics& n) {
  p.validate();
  n.validate();
  const AiryPsf c(core, n.quadrature);
  return table_cost(p, c.radial_scale_px(), c.max_radius_px(), n);
}

// Beyond the table (r >> R) the disc average of the core is its value plus
// (R^2/8) Laplacian (mean-value expansion); for an r^-3 tail, p (1 + 9 R^2 / (8 r^2))
// and, integrated from r outwards, (1 - EE_core(r)) (1 + 3 R^2 / (8 r^2)). The
// disc average also smooths the core's ring ripple, so 1 - EE_core is averaged
// over one radial scale (one Airy ring period) around r.
double DefocusPsf::tail_flux(double r) const {
  const double R = blur_radius_px(), P = core_->radial_scale_px();
  const double lo = std::max(0.0, r - 0.5 * P);
  const double mean_tail =
      integrate_gl([&](double x) { return 1.0 - core_->encircled_energy(x); }, lo, r + 0.5 * P, 8, 2) /
      (r + 0.5 * P - lo);
  return mean_tail * (1.0 + 3.0 * R * R / (8.0 * r * r));
}

double DefocusPsf::profile(double r) const {
  if (r < near_.end()) return near_.value(r);
  if (r < far_.end()) return far_.value(r);
  const double R = blur_radius_px();
  return tail_scale_ * core_->profile(r) * (1.0 + 9.0 * R * R / (8.0 * r * r));
}

double DefocusPsf::encircled_energy(double r) const {
  if (r <= table_end_) return near_.encircled(r) + far_.encircled(r);
  return 1.0 - tail_scale_ * tail_flux(r);
}

}  // namespace starsim::optics
