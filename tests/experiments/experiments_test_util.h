#pragma once
// Shared helpers of the experiments tests: small scenarios and temporary folders.
#include <filesystem>
#include <string>

#include "../scratch.h"
#include "starsim/experiments/microstep_scenario.h"

namespace starsim::experiments::test {

using starsim::test::scratch_root;

// A paper-like 8-bit sensor (the seed's 2048 px, 18 deg camera) with a short
// run list; `microstep` goes into [microstep], `runs` replaces the one run,
// `centroid` the [centroid] keys, and `extra` is appended (after [centroid]).
inline std::string small_scenario(const std::string& microstep = "", const std::string& runs = "",
                                  const std::string& extra = "",
                                  const std::string& centroid = "method = \"threshold_cog\"\nthreshold_dn = 120.0\n") {
  return R"([scene]
exposure_s = 0.1
seed = 7

[camera]
width_px = 2048
height_px = 2048
fov_x_deg = 18.0

[psf]
model = "gaussian"
sigma_px = 0.40

[detector]
fill_x = 0.75
placement = "insensitive_left"
background_e_per_px_s = 100.0
read_noise_e = 30.0
full_well_e = 20000.0
gain_e_per_dn = 40.0
bias_dn = 8.0
adc_bits = 8

[microstep]
electrons = 40000.0
)" + microstep + "\n" +
         (runs.empty() ? std::string(R"(
[[microstep.run]]
name = "cal"
direction_deg = 0.0
role = "calibration"
)")
                       : runs) +
         "\n[centroid]\n" + centroid + extra;
}

// A fresh empty folder under the build tree, removed first if it exists.
inline std::filesystem::path fresh_dir(const std::string& name) {
  const std::filesystem::path p = scratch_root("experiments") / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p.parent_path());
  return p;
}

}  // namespace starsim::experiments::test
