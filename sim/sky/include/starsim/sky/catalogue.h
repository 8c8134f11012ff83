#pragma once
// Star catalogues for star maps: the Yale Bright Star Catalogue as Debian's
// xplanet package installs it, any CSV catalogue, and a synthetic sky deeper
// than either.
//
// BSC (xplanet's /usr/share/xplanet/stars/BSC, from the BSC 5th revised
// edition, 9096 stars to V 7.96): '#' comments, then one star per line:
//   Dec (deg)  RA (hours)  V (mag)  "Name" (quoted)  HR  HD  SAO
// The id is the HR (BSC) number.
//
// CSV (io/csv.h): columns ra_deg, dec_deg, vmag (required), and optionally id
// (integer, default: the row number from 1), bv (B-V, mag), pmra_mas_yr
// (proper motion in RA, mu_alpha* = mu_alpha cos dec) and pmdec_mas_yr.
//
// Synthetic sky: stars uniform on the sphere (direction from CounterRng, so
// the same seed gives the same sky) whose cumulative count over the whole
// sky follows log10 N(< V) = a + b V, with a = 0.731, b = 0.495 fitted to the
// BSC's own counts (513, 1604 and 5023 stars brighter than V 4, 5 and 6,
// where it is complete); it gives N(< 9) = 1.5e5, as the general star counts
// do (Allen's Astrophysical Quantities, 4th ed., sec. 20.2), and it
// overestimates fainter (the slope flattens beyond V ~ 10). Magnitudes are
// drawn by inverting that law between mag_min and mag_max; B-V is 0.65 (a
// solar-type mean). The count is the law's, rounded.
//
// Errors: InputError "FILE:LINE: reason" for a malformed line or cell, an
// out-of-range RA (0 <= RA < 24 h / 360 deg) or Dec (|Dec| <= 90), a
// magnitude outside [-2, 30], or a duplicate id.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace starsim::sky {

struct CatalogueStar {
  std::int64_t id = 0;
  double ra_deg = 0, dec_deg = 0;  // ICRS (J2000), at the catalogue epoch
  double vmag = 0;
  std::optional<double> bv;        // B-V, mag
  double pmra_mas_yr = 0, pmdec_mas_yr = 0;  // mu_alpha* and mu_delta
};

struct Catalogue {
  std::string source;  // file path, or "synthetic (seed S)"
  std::vector<CatalogueStar> stars;
  // The stars with vmag <= limit, in catalogue order.
  Catalogue brighter_than(double vmag_limit) const;
};

// The default location of the BSC file (xplanet).
inline constexpr const char* kXplanetBsc = "/usr/share/xplanet/stars/BSC";

Catalogue read_bsc(const std::filesystem::path& path);
// The same on text already read; `source` names it in messages.
Catalogue parse_bsc(std::string_view text, const std::string& source);
Catalogue read_csv_catalogue(const std::filesystem::path& path);

struct SyntheticSkyParams {
  std::uint64_t seed = 1;
  double mag_min = -1.5, mag_max = 9.0;  // V range
  double log_n_a = 0.731, log_n_b = 0.495;  // log10 N(< V) = a + b V, whole sky
  // Throws ParamError("mag_max"/...) on a range that is empty or would hold more than 2e7 stars.
  void validate() const;
  double expected_count() const;  // N(< mag_max) - N(< mag_min)
};
Catalogue synthetic_sky(const SyntheticSkyParams& p);

}  // namespace starsim::sky
