// Catalogue readers and the synthetic sky (catalogue.h).
#include "starsim/sky/catalogue.h"

#include <charconv>
#include <cmath>
#include <numbers>
#include <set>
#include <sstream>

#include "starsim/core/error.h"
#include "starsim/core/limits.h"
#include "starsim/core/rng.h"
#include "starsim/core/run_inputs.h"
#include "starsim/io/csv.h"

namespace starsim::sky {

namespace {

[[noreturn]] void bad(const std::string& where, const std::string& reason) { throw InputError(where + ": " + reason); }

void check_star(const CatalogueStar& s, const std::string& where) {
  if (!(s.ra_deg >= 0.0 && s.ra_deg < 360.0)) bad(where, "RA must be in [0, 360) deg (0 .. 24 h)");
  if (!(std::abs(s.dec_deg) <= 90.0)) bad(where, "Dec must be in [-90, 90] deg");
  if (!(s.vmag >= -2.0 && s.vmag <= 30.0)) bad(where, "magnitude must be in [-2, 30]");
}

bool number(std::string_view t, double& v) {
  const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
  return r.ec == std::errc() && r.ptr == t.data() + t.size() && std::isfinite(v);
}

}  // namespace

Catalogue Catalogue::brighter_than(double limit) const {
  Catalogue c;
  c.source = source;
  for (const auto& s : stars)
    if (s.vmag <= limit) c.stars.push_back(s);
  return c;
}

Catalogue read_bsc(const std::filesystem::path& path) {
  std::string text = read_text_file(path, kMaxCsvBytes, "star catalogue");
  note_input(path);
  return parse_bsc(text, path.string());
}

Catalogue parse_bsc(std::string_view text, const std::string& source) {
  Catalogue c;
  c.source = source;
  std::istringstream in{std::string(text)};
  std::string line;
  std::set<std::int64_t> ids;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::string where = source + ":" + std::to_string(n);
    // Dec RA(h) V "Name" HR HD SAO; the name is quoted and may hold blanks.
    const std::size_t q0 = line.find('"'), q1 = q0 == std::string::npos ? q0 : line.find('"', q0 + 1);
    if (q1 == std::string::npos) bad(where, "expected Dec RA V \"Name\" HR HD SAO");
    std::istringstream head(line.substr(0, q0)), tail(line.substr(q1 + 1));
    std::string dec, ra, v, hr;
    if (!(head >> dec >> ra >> v) || !(tail >> hr)) bad(where, "expected Dec RA V \"Name\" HR HD SAO");
    CatalogueStar s;
    double ra_h = 0, id = 0;
    if (!number(dec, s.dec_deg) || !number(ra, ra_h) || !number(v, s.vmag) || !number(hr, id) ||
        id != std::floor(id) || id < 0 || id > 9007199254740992.0)
      bad(where, "Dec, RA and V must be numbers and HR an integer in 0 .. 2^53");
    s.ra_deg = ra_h * 15.0;
    s.id = std::int64_t(id);
    check_star(s, where);
    if (!ids.insert(s.id).second) bad(where, "HR " + std::to_string(s.id) + " appears twice");
    c.stars.push_back(s);
  }
  if (c.stars.empty()) bad(source, "no stars in the catalogue");
  return c;
}

Catalogue read_csv_catalogue(const std::filesystem::path& path) {
  const io::CsvTable t = io::read_csv(path);
  Catalogue c;
  c.source = path.string();
  const std::size_t ra = t.column("ra_deg"), dec = t.column("dec_deg"), v = t.column("vmag");
  const bool has_id = t.has_column("id"), has_bv = t.has_column("bv");
  const bool has_pm = t.has_column("pmra_mas_yr") || t.has_column("pmdec_mas_yr");
  std::set<std::int64_t> ids;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    const std::string where = path.string() + ":" + std::to_string(t.line(r));
    CatalogueStar s;
    s.ra_deg = t.number(r, ra);
    s.dec_deg = t.number(r, dec);
    s.vmag = t.number(r, v);
    s.id = has_id ? t.integer_in(r, t.column("id"), 0, (1LL << 53)) : std::int64_t(r + 1);
    if (has_bv && !t.empty(r, t.column("bv"))) s.bv = t.number(r, t.column("bv"));
    if (has_pm) {
      s.pmra_mas_yr = t.has_column("pmra_mas_yr") ? t.number(r, t.column("pmra_mas_yr")) : 0.0;
      s.pmdec_mas_yr = t.has_column("pmdec_mas_yr") ? t.number(r, t.column("pmdec_mas_yr")) : 0.0;
    }
    check_star(s, where);
    if (s.bv && !(*s.bv >= -1.0 && *s.bv <= 5.0)) bad(where, "column 'bv': B-V must be in [-1, 5] mag");
    if (!std::isfinite(s.pmra_mas_yr) || !std::isfinite(s.pmdec_mas_yr) || std::abs(s.pmra_mas_yr) > 2e4 ||
        std::abs(s.pmdec_mas_yr) > 2e4)
      bad(where, "proper motions must be finite and within 20000 mas/yr");
    if (!ids.insert(s.id).second) bad(where, "id " + std::to_string(s.id) + " appears twice");
    c.stars.push_back(s);
  }
  if (c.stars.empty()) bad(path.string(), "no stars in the catalogue");
  return c;
}

void SyntheticSkyParams::validate() const {
  require(std::isfinite(mag_min) && std::isfinite(mag_max) && mag_min < mag_max, "mag_max",
          "the magnitude range must not be empty");
  require(mag_min >= -2.0 && mag_max <= 30.0, "mag_max", "magnitudes must be in [-2, 30]");
  require(std::isfinite(log_n_a) && std::isfinite(log_n_b) && log_n_b > 0, "log_n_b", "the count law must rise");
  require(expected_count() <= 2e7, "mag_max",
          "the sky would hold " + std::to_string(std::llround(expected_count())) + " stars, more than 2e7");
}

double SyntheticSkyParams::expected_count() const {
  return std::pow(10.0, log_n_a + log_n_b * mag_max) - std::pow(10.0, log_n_a + log_n_b * mag_min);
}

Catalogue synthetic_sky(const SyntheticSkyParams& p) {
  p.validate();
  Catalogue c;
  c.source = "synthetic (seed " + std::to_string(p.seed) + ")";
  const std::int64_t n = std::llround(p.expected_count());
  const double lo = std::pow(10.0, p.log_n_b * p.mag_min), hi = std::pow(10.0, p.log_n_b * p.mag_max);
  c.stars.reserve(std::size_t(n));
  for (std::int64_t i = 0; i < n; ++i) {
    CounterRng rng(p.seed, Stream::Scene, 0, std::uint64_t(i));
    CatalogueStar s;
    s.id = i + 1;
    const double z = 2.0 * rng.uniform() - 1.0, phi = 2.0 * std::numbers::pi * rng.uniform();
    s.dec_deg = std::asin(z) * 180.0 / std::numbers::pi;
    s.ra_deg = phi * 180.0 / std::numbers::pi;
    if (s.ra_deg >= 360.0) s.ra_deg -= 360.0;
    s.vmag = std::log10(lo + rng.uniform() * (hi - lo)) / p.log_n_b;  // inverse of N(< V) ~ 10^(b V)
    s.bv = 0.65;
    c.stars.push_back(s);
  }
  return c;
}

}  // namespace starsim::sky
