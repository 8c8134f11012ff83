#pragma once
// Per-frame noise sources: sky/stray-light background, shot noise and read
// noise (EMVA 1288 linear model, docs/physics.md section 7).
//
// | key                    | unit    | default | meaning                                  |
// |------------------------|---------|---------|------------------------------------------|
// | background_e_per_px_s  | e-/px/s | 0       | sky + stray light photo-electron rate    |
// | shot_noise             | bool    | true    | Poisson electrons; false = mean value    |
// | read_noise_e           | e- rms  | 0       | Gaussian read noise, added after full well |
//
// Background is sky / stray light: its photo-electrons carry the PRNU like the
// star's (EMVA 1288 measures PRNU on flat illumination); the dark signal does
// not. Signal, background and dark electrons
// are independent Poisson variables, so their sum is drawn as one Poisson of
// the summed mean.
namespace starsim::detector {

struct NoiseParams {
  double background_e_per_px_s = 0.0;
  bool shot_noise = true;
  double read_noise_e = 0.0;
  void validate() const;  // throws ParamError(key, reason)
};

}  // namespace starsim::detector
