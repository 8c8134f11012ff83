#include "starsim/starmap/wcs.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Dense>

namespace starsim::starmap {

namespace {

constexpr double kPi = 3.14159265358979323846;

double dot(const sky::Vec3& a, const sky::Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

io::FitsKeyword num(const std::string& k, double v, const std::string& c) { return {k, v, "", c, false}; }
io::FitsKeyword text(const std::string& k, const std::string& v, const std::string& c) { return {k, 0.0, v, c, false}; }
io::FitsKeyword integer(const std::string& k, int v, const std::string& c) { return {k, double(v), "", c, true}; }

// Exponent pairs (p, q) with 2 <= p + q <= order.
std::vector<std::pair<int, int>> sip_terms(int order) {
  std::vector<std::pair<int, int>> t;
  for (int d = 2; d <= order; ++d)
    for (int p = d; p >= 0; --p) t.emplace_back(p, d - p);
  return t;
}

// Least-squares polynomial (terms above) of (from -> to - from) on scaled coordinates; coefficients
// in px units; returns the largest residual.
double fit_sip(const std::vector<std::pair<double, double>>& from, const std::vector<std::pair<double, double>>& to,
               int order, double scale, std::vector<double>& ca, std::vector<double>& cb) {
  const auto terms = sip_terms(order);
  const Eigen::Index n = Eigen::Index(from.size()), m = Eigen::Index(terms.size());
  Eigen::MatrixXd A(n, m);
  Eigen::VectorXd ru(n), rv(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double u = from[std::size_t(i)].first / scale, v = from[std::size_t(i)].second / scale;
    for (Eigen::Index j = 0; j < m; ++j)
      A(i, j) = std::pow(u, terms[std::size_t(j)].first) * std::pow(v, terms[std::size_t(j)].second);
    ru(i) = to[std::size_t(i)].first - from[std::size_t(i)].first;
    rv(i) = to[std::size_t(i)].second - from[std::size_t(i)].second;
  }
  const auto qr = A.colPivHouseholderQr();
  const Eigen::VectorXd xa = qr.solve(ru), xb = qr.solve(rv);
  const double worst = std::max(((A * xa) - ru).cwiseAbs().maxCoeff(), ((A * xb) - rv).cwiseAbs().maxCoeff());
  ca.resize(std::size_t(m));
  cb.resize(std::size_t(m));
  for (Eigen::Index j = 0; j < m; ++j) {
    const double s = std::pow(scale, terms[std::size_t(j)].first + terms[std::size_t(j)].second);
    ca[std::size_t(j)] = xa(j) / s;
    cb[std::size_t(j)] = xb(j) / s;
  }
  return worst;
}

void add_sip(std::vector<io::FitsKeyword>& k, const std::string& a, const std::string& b, int order,
             const std::vector<double>& ca, const std::vector<double>& cb, const std::string& what) {
  k.push_back(integer(a + "_ORDER", order, "SIP polynomial order, " + what));
  k.push_back(integer(b + "_ORDER", order, "SIP polynomial order, " + what));
  const auto terms = sip_terms(order);
  for (std::size_t j = 0; j < terms.size(); ++j) {
    const std::string pq = std::to_string(terms[j].first) + "_" + std::to_string(terms[j].second);
    k.push_back(num(a + "_" + pq, ca[j], ""));
  }
  for (std::size_t j = 0; j < terms.size(); ++j) {
    const std::string pq = std::to_string(terms[j].first) + "_" + std::to_string(terms[j].second);
    k.push_back(num(b + "_" + pq, cb[j], ""));
  }
}

}  // namespace

Wcs tan_sip_wcs(const sky::Attitude& att, const optics::Camera& cam) {
  const sky::Pointing p = att.pointing();
  const double a0 = p.ra_deg * kPi / 180, d0 = p.dec_deg * kPi / 180;
  const sky::Vec3 e{-std::sin(a0), std::cos(a0), 0.0};
  const sky::Vec3 n{-std::sin(d0) * std::cos(a0), -std::sin(d0) * std::sin(a0), std::cos(d0)};
  const auto& R = att.matrix();
  const double f = cam.focal_length_px(), k = 180.0 / kPi / f;
  // CD = k M^T, M = [[x.e, x.n], [y.e, y.n]].
  const double m00 = dot(R[0], e), m01 = dot(R[0], n), m10 = dot(R[1], e), m11 = dot(R[1], n);
  const double cx = cam.principal_x_px(), cy = cam.principal_y_px();
  const bool distorted = cam.params().k1 != 0 || cam.params().k2 != 0;

  Wcs w;
  auto& kw = w.keywords;
  kw.push_back(integer("WCSAXES", 2, "number of WCS axes"));
  kw.push_back(text("CTYPE1", distorted ? "RA---TAN-SIP" : "RA---TAN", "gnomonic projection"));
  kw.push_back(text("CTYPE2", distorted ? "DEC--TAN-SIP" : "DEC--TAN", "gnomonic projection"));
  kw.push_back(text("CUNIT1", "deg", ""));
  kw.push_back(text("CUNIT2", "deg", ""));
  kw.push_back(num("CRPIX1", cx + 1, "principal point, FITS pixel (x + 1)"));
  kw.push_back(num("CRPIX2", cy + 1, "principal point, FITS pixel (y + 1)"));
  kw.push_back(num("CRVAL1", p.ra_deg, "[deg] boresight RA (ICRS)"));
  kw.push_back(num("CRVAL2", p.dec_deg, "[deg] boresight Dec (ICRS)"));
  kw.push_back(num("CD1_1", k * m00, "[deg/px]"));
  kw.push_back(num("CD1_2", k * m10, "[deg/px]"));
  kw.push_back(num("CD2_1", k * m01, "[deg/px]"));
  kw.push_back(num("CD2_2", k * m11, "[deg/px]"));
  kw.push_back(num("LONPOLE", 180.0, "[deg] native longitude of the celestial pole"));
  kw.push_back(text("RADESYS", "ICRS", "celestial frame"));
  if (!distorted) return w;

  // Grid of distorted pixels over the frame, and their undistorted positions.
  const auto& fr = cam.frame();
  std::vector<std::pair<double, double>> dist, undist;
  constexpr int kGrid = 41;
  for (int j = 0; j < kGrid; ++j)
    for (int i = 0; i < kGrid; ++i) {
      const double x = -0.5 + fr.width_px * double(i) / (kGrid - 1), y = -0.5 + fr.height_px * double(j) / (kGrid - 1);
      const optics::FieldAngles fa = cam.field_angles(x, y);
      dist.emplace_back(x - cx, y - cy);
      undist.emplace_back(f * std::tan(fa.x_deg * kPi / 180), f * std::tan(fa.y_deg * kPi / 180));
    }
  const double scale = 0.5 * std::max(fr.width_px, fr.height_px);
  std::vector<double> ca, cb, cap, cbp;
  int order = 3;
  for (; order <= 9; order += 2) {
    w.sip_max_residual_px = fit_sip(dist, undist, order, scale, ca, cb);
    if (w.sip_max_residual_px < 1e-3) break;
  }
  order = std::min(order, 9);
  w.sip_order = order;
  const int inv_order = std::max(order, 5);
  fit_sip(undist, dist, inv_order, scale, cap, cbp);
  add_sip(kw, "A", "B", order, ca, cb, "distorted -> undistorted pixel");
  add_sip(kw, "AP", "BP", inv_order, cap, cbp, "undistorted -> distorted pixel");
  return w;
}

}  // namespace starsim::starmap
