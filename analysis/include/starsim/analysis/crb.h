#pragma once
// Cramer-Rao lower bound on the position of a pixel-integrated Gaussian star
// (docs/physics.md section 8.3; e.g. Winick 1986, JOSA A 3, 1809). Pixel means
//   mu_i = N p_i(x0, y0) + b,
// p_i the Gaussian integrated over pixel i's photosensitive rectangle; noise
// Poisson plus Gaussian read noise sigma_r, approximated as var_i = mu_i + sigma_r^2:
//   I_kl = sum_i (d mu_i/d theta_k)(d mu_i/d theta_l) / (mu_i + sigma_r^2),
//   sigma_x >= 1/sqrt(I_xx)   (position only, other parameters known),
//   sigma_x >= sqrt((I^-1)_xx) (joint: theta = x0, y0, N, b, sigma all unknown).
// The sum runs over the (2*half_width+1)^2 pixels around the star's pixel.
//
// Parameters (CrbParams):
//   name            unit   default  meaning
//   flux_e          e-     -        N, electrons on a 100%-fill-factor pixel grid (> 0)
//   sigma_px        px     -        Gaussian PSF sigma (> 0)
//   background_e    e-/px  0        b, expected background per pixel (>= 0)
//   read_noise_e    e-     0        sigma_r, per pixel (>= 0)
//   x_px, y_px      px     0, 0     star position (only its sub-pixel part matters)
//   aperture_*      px     +-0.5    photosensitive rectangle relative to the pixel centre
//   half_width_px   px     0        window half-width; 0 = ceil(6 sigma) + 1
// Shot noise only, large N: sigma_x ~ sqrt(sigma^2 + 1/12) / sqrt(N).
namespace starsim::analysis {

struct CrbParams {
  double flux_e = 0.0;
  double sigma_px = 0.0;
  double background_e = 0.0;
  double read_noise_e = 0.0;
  double x_px = 0.0, y_px = 0.0;
  double aperture_x_lo = -0.5, aperture_x_hi = 0.5;
  double aperture_y_lo = -0.5, aperture_y_hi = 0.5;
  int half_width_px = 0;
  void validate() const;  // throws ParamError
};

struct CrbResult {
  double sigma_x_px = 0.0, sigma_y_px = 0.0;              // position only: 1/sqrt(I_xx)
  double sigma_x_joint_px = 0.0, sigma_y_joint_px = 0.0;  // all five parameters unknown
  double fisher_xx = 0.0, fisher_yy = 0.0, fisher_xy = 0.0;  // 1/px^2
};

CrbResult cramer_rao_bound(const CrbParams& p);

}  // namespace starsim::analysis
