#include "starsim/detector/adc.h"

#include <cmath>

#include "starsim/core/error.h"

namespace starsim::detector {

void AdcParams::validate() const {
  require(std::isfinite(gain_e_per_dn) && gain_e_per_dn > 0.0, "gain_e_per_dn",
          "must be finite and > 0");
  require(std::isfinite(bias_dn) && bias_dn >= 0.0, "bias_dn", "must be finite and >= 0");
  require(adc_bits >= 1 && adc_bits <= 16, "adc_bits", "must be in 1..16");
}

}  // namespace starsim::detector
