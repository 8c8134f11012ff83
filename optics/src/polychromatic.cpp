// PolychromaticPsf (parameter table and equations in polychromatic.h).
#include "starsim/optics/polychromatic.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "starsim/core/error.h"

namespace starsim::optics {
namespace {

// CODATA 2018 exact SI values.
constexpr double kPlanck = 6.62607015e-34;     // J s
constexpr double kLight = 299792458.0;         // m / s
constexpr double kBoltzmann = 1.380649e-23;    // J / K

// Photon spectral radiance B_lambda lambda / (h c), up to a constant factor (Planck 1901).
double photon_planck(double lambda, double T) {
  return 2.0 * kLight / std::pow(lambda, 4) / std::expm1(kPlanck * kLight / (lambda * kBoltzmann * T));
}

}  // namespace

void PolychromaticParams::validate() const {
  require(std::isfinite(temperature_K) && temperature_K > 0, "temperature_K", "must be positive");
  require(std::isfinite(wavelength_min_m) && wavelength_min_m > 0, "wavelength_min_m", "must be positive");
  require(std::isfinite(wavelength_max_m) && wavelength_max_m > wavelength_min_m, "wavelength_max_m",
          "must be greater than wavelength_min_m");
  require(wavelength_samples >= 1 && wavelength_samples <= 256, "wavelength_samples", "must be in 1..256");
  for (std::size_t i = 0; i < qe_curve.size(); ++i) {
    const QePoint& q = qe_curve[i];
    require(std::isfinite(q.wavelength_m) && q.wavelength_m > 0, "qe_curve",
            "wavelengths must be positive (point " + std::to_string(i) + ")");
    require(std::isfinite(q.qe) && q.qe >= 0 && q.qe <= 1, "qe_curve",
            "qe must be in [0, 1] (point " + std::to_string(i) + ")");
    require(i == 0 || q.wavelength_m > qe_curve[i - 1].wavelength_m, "qe_curve",
            "wavelengths must increase (point " + std::to_string(i) + ")");
  }
  double total = 0;
  for (const SpectralSample& s : spectral_samples(*this)) total += s.weight;
  require(total > 0, "qe_curve", "no detected photons in [wavelength_min_m, wavelength_max_m]");
}

double interpolate_qe(std::span<const QePoint> c, double lambda) {
  if (c.empty()) return 1.0;
  if (lambda < c.front().wavelength_m || lambda > c.back().wavelength_m) return 0.0;
  if (c.size() == 1) return c.front().qe;
  const auto it = std::upper_bound(c.begin(), c.end(), lambda,
                                   [](double l, const QePoint& q) { return l < q.wavelength_m; });
  if (it == c.end()) return c.back().qe;
  const QePoint& b = *it;
  const QePoint& a = *(it - 1);
  const double t = (lambda - a.wavelength_m) / (b.wavelength_m - a.wavelength_m);
  return a.qe + t * (b.qe - a.qe);
}

std::vector<SpectralSample> spectral_samples(const PolychromaticParams& p) {
  const int n = p.wavelength_samples;
  const double dl = (p.wavelength_max_m - p.wavelength_min_m) / n;
  std::vector<SpectralSample> s(std::size_t(std::max(n, 0)));
  double total = 0;
  for (int i = 0; i < n; ++i) {
    const double l = p.wavelength_min_m + (i + 0.5) * dl;
    s[i] = {l, photon_planck(l, p.temperature_K) * interpolate_qe(p.qe_curve, l) * dl};
    total += s[i].weight;
  }
  if (total > 0)
    for (SpectralSample& x : s) x.weight /= total;
  return s;
}

void PolychromaticNumerics::validate() const {
  quadrature.validate();
  require(table_samples_per_scale >= 2 && table_samples_per_scale <= 4096, "table_samples_per_scale",
          "must be in 2..4096");
}

PolychromaticPsf::PolychromaticPsf(const PolychromaticParams& p, const AiryParams& optics,
                                   const PolychromaticNumerics& n)
    : RadialPsf(n.quadrature) {
  p.validate();
  n.validate();
  for (const SpectralSample& s : spectral_samples(p)) {
    if (s.weight == 0) continue;  // outside the QE curve
    AiryParams a = optics;
    a.wavelength_m = s.wavelength_m;
    samples_.push_back(s);
    mono_.push_back(std::make_shared<AiryPsf>(a, n.quadrature));
  }
  scale_ = mono_.front()->radial_scale_px();
  for (const auto& m : mono_) {
    scale_ = std::min(scale_, m->radial_scale_px());
    cap_ = std::max(cap_, m->max_radius_px());
  }
  table_ = RadialTable(0.0, scale_ / n.table_samples_per_scale, std::numbers::sqrt2 * cap_ + 1.0,
                       [this](double r) { return direct_profile(r); });
}

TableCost PolychromaticPsf::table_cost(const PolychromaticParams& p, const AiryParams& optics,
                                       const PolychromaticNumerics& n, const DefocusParams* defocus) {
  p.validate();
  n.validate();
  double scale = 0, cap = 0, count = 0;
  for (const SpectralSample& s : spectral_samples(p)) {
    if (s.weight == 0) continue;
    AiryParams a = optics;
    a.wavelength_m = s.wavelength_m;
    const AiryPsf mono(a, n.quadrature);  // cheap: no table
    scale = count == 0 ? mono.radial_scale_px() : std::min(scale, mono.radial_scale_px());
    cap = std::max(cap, mono.max_radius_px());
    ++count;
  }
  TableCost c;
  c.nodes = std::ceil((std::numbers::sqrt2 * cap + 1.0) / (scale / n.table_samples_per_scale)) + 6.0;
  c.evaluations = c.nodes * count;
  if (defocus) {
    defocus->validate();
    c += DefocusPsf::table_cost(*defocus, scale, cap, DefocusNumerics{n.quadrature, n.table_samples_per_scale});
  }
  return c;
}

PolychromaticPsf::PolychromaticPsf(const PolychromaticParams& p, const AiryParams& optics,
                                   const DefocusParams& defocus, const PolychromaticNumerics& n)
    : PolychromaticPsf(p, optics, n) {
  defocus.validate();
  auto focused = std::make_shared<PolychromaticPsf>(*this);  // still focused: blur_ is unset
  blur_ = std::make_shared<DefocusPsf>(defocus, std::move(focused),
                                       DefocusNumerics{n.quadrature, n.table_samples_per_scale});
}

double PolychromaticPsf::radial_scale_px() const { return blur_ ? blur_->radial_scale_px() : scale_; }
double PolychromaticPsf::max_radius_px() const { return blur_ ? blur_->max_radius_px() : cap_; }

double PolychromaticPsf::direct_profile(double r) const {
  double v = 0;
  for (std::size_t i = 0; i < mono_.size(); ++i) v += samples_[i].weight * mono_[i]->profile(r);
  return v;
}

double PolychromaticPsf::profile(double r) const {
  if (blur_) return blur_->profile(r);
  return r < table_.end() ? table_.value(r) : direct_profile(r);
}

double PolychromaticPsf::encircled_energy(double r) const {
  if (blur_) return blur_->encircled_energy(r);
  double e = 0;
  for (std::size_t i = 0; i < mono_.size(); ++i) e += samples_[i].weight * mono_[i]->encircled_energy(r);
  return e;
}

double PolychromaticPsf::mean_wavelength_m() const {
  double m = 0;
  for (const SpectralSample& s : samples_) m += s.weight * s.wavelength_m;
  return m;
}

}  // namespace starsim::optics
