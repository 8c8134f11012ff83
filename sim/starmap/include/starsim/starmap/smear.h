#pragma once
// Motion smear: a fixed sky direction seen by a camera turning at a constant
// body rate during the exposure traces a track on the focal plane; the
// exposure's image is the PSF integrated along it in time.
//
//   parameter      unit   default  meaning
//   rate_rad_s     rad/s  0        body angular rate about the camera axes (x, y, z)
//   step_px        px     0.5      accuracy knob (render.smear_step_px): track length per
//                                  3-point Gauss-Legendre segment
//
// Attitude at time t (s from the reference time): the camera turned by the
// rotation vector rate t (attitude.h rotated(): R(t) = Rot(rate t)^T R(0)),
// exact for a constant body rate. The track is integrated in time by the
// composite 3-point Gauss-Legendre rule (nodes 0, +-sqrt(3/5) of each segment,
// weights 8/9, 5/9; Abramowitz & Stegun 25.4.29) on n = ceil(L / step_px)
// equal time segments, L the track length (a 64-chord polygon); its error on a
// pixel is O((step / sigma)^6) of the PSF's peak, below 1e-6 of the flux at the default step for
// sigma >= 0.5 px. Weights sum to 1, so the flux is conserved exactly.
#include <vector>

#include "starsim/optics/camera.h"
#include "starsim/render/scene.h"
#include "starsim/sky/attitude.h"

namespace starsim::starmap {

// The attitude at time t_s of a camera at `a0` at t = 0 turning at rate_rad_s (camera axes).
sky::Attitude attitude_at(const sky::Attitude& a0, const sky::Vec3& rate_rad_s, double t_s);

// Pixel position of the ICRS direction v at time t_s; false when it is behind the camera.
bool position_at(const sky::Vec3& v_icrs, const sky::Attitude& a0, const sky::Vec3& rate_rad_s, double t_s,
                 const optics::Camera& cam, optics::PixelPosition& out);

// Quadrature samples of the track of v over [t0_s, t1_s] (t1 > t0); empty when the rate is zero
// (a static star). InputError-free: a direction that goes behind the camera gives an empty track.
std::vector<render::TrackSample> smear_track(const sky::Vec3& v_icrs, const sky::Attitude& a0,
                                             const sky::Vec3& rate_rad_s, double t0_s, double t1_s,
                                             const optics::Camera& cam, double step_px);

}  // namespace starsim::starmap
