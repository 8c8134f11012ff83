// Building the frames of a star map (starmap.h).
#include "starsim/starmap/starmap.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "starsim/core/error.h"
#include "starsim/core/limits.h"
#include "starsim/core/rng.h"
#include "starsim/optics/photometry.h"
#include "starsim/sky/projection.h"
#include "starsim/starmap/smear.h"

namespace starsim::starmap {

namespace {

constexpr double kPi = 3.14159265358979323846;

sky::Catalogue load_catalogue(const StarmapScenario& s) {
  sky::Catalogue c;
  switch (s.sky.source) {
    case SkySpec::Source::Bsc: c = sky::read_bsc(s.sky.file); break;
    case SkySpec::Source::Csv: c = sky::read_csv_catalogue(s.sky.file); break;
    case SkySpec::Source::Synthetic: {
      sky::SyntheticSkyParams p;
      p.seed = derive_seed(s.base.seed, "sky");
      p.mag_min = s.sky.synthetic_mag_min;
      p.mag_max = s.sky.mag_limit;
      try {
        p.validate();
      } catch (const ParamError& e) {
        throw InputError(s.base.file + ": key 'sky.mag_limit': " + e.reason());
      }
      check_memory(double(sizeof(sky::CatalogueStar)) * p.expected_count(), s.base.file + ": key 'sky.mag_limit'",
                   "the synthetic sky");
      return sky::synthetic_sky(p);
    }
  }
  return c.brighter_than(s.sky.mag_limit);
}

// Blackbody temperature of a star of colour B-V (Ballesteros 2012, EPL 97, 34008, Eq. 14).
double bv_temperature_k(double bv) { return 4600.0 * (1.0 / (0.92 * bv + 1.7) + 1.0 / (0.92 * bv + 0.62)); }

}  // namespace

Starmap::Starmap(const StarmapScenario& s)
    : s_(s), cat_(load_catalogue(s)), scene_(render::SceneParts::of(s.base), {}) {}

sky::Attitude Starmap::random_attitude(std::uint64_t seed, int index) {
  CounterRng rng(derive_seed(seed, "attitude"), Stream::Scene, std::uint32_t(index), 0);
  const double u1 = rng.uniform(), u2 = 2 * kPi * rng.uniform(), u3 = 2 * kPi * rng.uniform();
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  return sky::Attitude::from_quaternion({b * std::cos(u3), a * std::sin(u2), a * std::cos(u2), b * std::sin(u3)});
}

StarmapFrame Starmap::frame(int index, std::uint64_t seed) const {
  const optics::Camera& cam = scene_.camera();
  const scene::RenderSettings& rs = s_.base.render;
  const double T = s_.base.exposure_s;
  StarmapFrame f;
  f.index = index;
  f.t_mid_s = index * s_.motion.frame_interval_s;
  const sky::Attitude a0 = s_.attitude.random ? random_attitude(seed, index) : s_.attitude.attitude;
  const sky::Vec3& w = s_.motion.rate_rad_s;
  const double t_ref = s_.attitude.random ? f.t_mid_s : 0.0;  // random: each frame's own attitude at its mid-exposure
  f.attitude = attitude_at(a0, w, f.t_mid_s - t_ref);
  const double jd = s_.sky.apparent.epoch_jd + f.t_mid_s / 86400.0;
  const double jd_start = jd - 0.5 * T / 86400.0;
  f.date_obs = sky::format_iso_datetime(jd_start);
  f.mjd_obs = jd_start - 2400000.5;
  sky::ApparentParams ap = s_.sky.apparent;
  ap.epoch_jd = jd;
  const sky::Vec3 v_obs = sky::observer_velocity(ap);

  // Margin: the PSF window plus half the track (the star's position moves by up to |w| T / 2 rad).
  const double wn = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  const double half_track_px = 0.5 * wn * T * cam.focal_length_px() * 1.5;
  const double margin = rs.max_radius_px + half_track_px + 2.0;
  const auto projected = sky::project_catalogue(cat_, f.attitude, cam, margin, jd, v_obs);
  const optics::Photometry phot(s_.base.photometry);
  const Window frame = scene_.frame();
  for (const auto& p : projected) {
    render::StarInstance in;
    in.id = p.star.id;
    in.field_x_deg = p.field_x_deg;
    in.field_y_deg = p.field_y_deg;
    in.magnitude = p.star.vmag;
    in.electrons = phot.electrons(p.star.vmag, T) * cam.relative_illumination(p.field_x_deg, p.field_y_deg);
    scene::PsfSpec spec = s_.base.psf;
    if (s_.sky.colour_temperature && p.star.bv)
      spec.polychromatic.temperature_K = std::clamp(bv_temperature_k(*p.star.bv), 1000.0, 50000.0);
    in.psf = scene::build_psf(spec, p.field_x_deg, p.field_y_deg);
    const render::WindowSize ws = render::window_size(*in.psf, rs);
    in.window_radius_px = ws.radius_px;
    in.window_capped = ws.capped;
    StarTruth t;
    t.frame = index;
    t.id = p.star.id;
    t.x_mid_px = t.x_start_px = t.x_end_px = p.x_px;
    t.y_mid_px = t.y_start_px = t.y_end_px = p.y_px;
    in.x_px = p.x_px;
    in.y_px = p.y_px;
    if (s_.motion.moving()) {
      in.track = smear_track(p.direction, f.attitude, w, -0.5 * T, 0.5 * T, cam, rs.smear_step_px);
      if (in.track.empty()) continue;  // goes behind the camera during the exposure: never on the frame
      double sx = 0, sy = 0;
      for (const auto& q : in.track) {
        sx += q.weight * q.x_px;
        sy += q.weight * q.y_px;
      }
      in.x_px = sx;
      in.y_px = sy;
      optics::PixelPosition a, b;
      if (position_at(p.direction, f.attitude, w, -0.5 * T, cam, a)) {
        t.x_start_px = a.x_px;
        t.y_start_px = a.y_px;
      }
      if (position_at(p.direction, f.attitude, w, 0.5 * T, cam, b)) {
        t.x_end_px = b.x_px;
        t.y_end_px = b.y_px;
      }
    }
    in.in_frame = in.x_px >= -0.5 && in.x_px < frame.width - 0.5 && in.y_px >= -0.5 && in.y_px < frame.height - 0.5;
    in.flux_in_frame_e = render::instance_flux_on(in, frame);
    t.x_px = in.x_px;
    t.y_px = in.y_px;
    t.flux_e = in.electrons;
    t.flux_in_frame_e = in.flux_in_frame_e;
    t.vmag = p.star.vmag;
    t.bv = p.star.bv ? *p.star.bv : std::numeric_limits<double>::quiet_NaN();
    t.field_x_deg = p.field_x_deg;
    t.field_y_deg = p.field_y_deg;
    sky::vector_to_radec(p.direction, t.ra_deg, t.dec_deg);
    t.catalogue_ra_deg = p.star.ra_deg;
    t.catalogue_dec_deg = p.star.dec_deg;
    t.in_frame = in.in_frame;
    f.stars.push_back(std::move(in));
    f.truth.push_back(t);
  }
  return f;
}

void flag_saturated(StarmapFrame& f, const ImageF& dn, double saturation_dn) {
  const Window w = dn.window();
  auto hit = [&](double x, double y) {
    const int cx = int(std::lround(x)), cy = int(std::lround(y));
    for (int j = cy - 1; j <= cy + 1; ++j)
      for (int i = cx - 1; i <= cx + 1; ++i)
        if (i >= w.x0 && i < w.x1() && j >= w.y0 && j < w.y1() && dn.row(j - w.y0)[i - w.x0] >= saturation_dn)
          return true;
    return false;
  };
  for (std::size_t k = 0; k < f.stars.size(); ++k) {
    const auto& st = f.stars[k];
    if (!(std::fabs(st.x_px) < 1e7 && std::fabs(st.y_px) < 1e7)) continue;
    bool sat = hit(st.x_px, st.y_px);
    for (std::size_t q = 0; !sat && q < st.track.size(); ++q) sat = hit(st.track[q].x_px, st.track[q].y_px);
    f.truth[k].saturated = sat;
  }
}

}  // namespace starsim::starmap
