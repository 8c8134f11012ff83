#pragma once
// Conversion to digital numbers: gain, bias (offset) and an ADC of adc_bits
// with rounding and clipping (EMVA 1288, docs/physics.md section 7).
//
// | key           | unit  | default | meaning                                     |
// |---------------|-------|---------|---------------------------------------------|
// | gain_e_per_dn | e-/DN | 1       | electrons per DN (FITS GAIN); K = 1/gain    |
// | bias_dn       | DN    | 0       | offset added before quantisation, >= 0      |
// | adc_bits      | bit   | 16      | 1..16; output in [0, 2^adc_bits - 1]        |
//
//   DN = clip(round(bias_dn + K e), 0, 2^adc_bits - 1),  K = 1 / gain_e_per_dn (DN/e-),
// with round half up. Quantisation adds 1/12 DN^2 of variance.
namespace starsim::detector {

struct AdcParams {
  double gain_e_per_dn = 1.0;
  double bias_dn = 0.0;
  int adc_bits = 16;
  void validate() const;  // throws ParamError(key, reason)

  double max_dn() const { return double((1u << adc_bits) - 1u); }
  double k_dn_per_e() const { return 1.0 / gain_e_per_dn; }
};

// Rounds and clips x (DN before quantisation) to an integer in [0, max_dn].
// Clipping first and then adding 1/2 and truncating equals rounding half up
// and then clipping, and keeps the conversion in range.
inline float quantize_dn(double x, double max_dn) {
  x = x > 0.0 ? x : 0.0;  // also NaN -> 0
  x = x < max_dn ? x : max_dn;
  return float(int(x + 0.5));  // x + 1/2 < max_dn + 1, x >= 0: truncation = floor
}

}  // namespace starsim::detector
