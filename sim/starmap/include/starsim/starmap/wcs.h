#pragma once
// The world coordinate system of a star map: a gnomonic (TAN) projection
// about the boresight (Calabretta & Greisen 2002, A&A 395, 1077, sec. 5.1.3),
// with SIP polynomials for the camera's radial distortion (Shupe et al. 2005,
// ASP Conf. Ser. 347, 491), as FITS keywords that astropy.wcs, ds9 and
// astrometry tools read.
//
// Derivation: a direction v has camera coordinates R v; the undistorted pixel
// offset from the principal point is (U, V) = f (x.v, y.v) / (z.v), with x, y, z
// the camera axes (rows of R). Its standard coordinates are
// (xi, eta) = (e.v, n.v) / (z.v), e, n the east and north unit vectors at the
// boresight (z = CRVAL). x and y lie in the tangent plane, so
// (U, V) = f M (xi, eta) with M = [[x.e, x.n], [y.e, y.n]] orthogonal and
//   CD = (180 / pi) / f * M^T   (deg / px),   CRPIX = principal point + 1,
// LONPOLE = 180 deg (written, since it is not the default at a pole).
// Distortion: SIP's A, B map a distorted pixel offset (u, v) to the undistorted
// (U, V) = (u + A(u, v), v + B(u, v)); fitted by least squares on a 41 x 41 grid
// over the frame, at the lowest order in 3, 5, 7, 9 whose largest residual is
// below 1e-3 px. AP, BP (the inverse) are exact at order >= 5: u - U = U (D - 1),
// D = 1 + k1 r^2 + k2 r^4, a polynomial of degree 5 in (U, V).
#include <vector>

#include "starsim/io/frame.h"
#include "starsim/optics/camera.h"
#include "starsim/sky/attitude.h"

namespace starsim::starmap {

struct Wcs {
  std::vector<io::FitsKeyword> keywords;
  int sip_order = 0;                 // 0: no distortion, plain TAN
  double sip_max_residual_px = 0.0;  // largest residual of the A, B fit on its grid
};

Wcs tan_sip_wcs(const sky::Attitude& attitude, const optics::Camera& cam);

}  // namespace starsim::starmap
