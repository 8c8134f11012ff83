// libFuzzer target: the CSV star catalogue reader, starsim::sky::read_csv_catalogue
// (ra_deg, dec_deg, vmag, optional id, bv, pmra_mas_yr, pmdec_mas_yr), on a
// temporary file holding the input.
//
// Expected failures are starsim::InputError; anything else is a finding.
// Every accepted star must be in range, with unique ids.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <set>
#include <string>

#include "fuzz_common.h"
#include "starsim/core/error.h"
#include "starsim/sky/catalogue.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = starsim_fuzz::empty_base_dir() + "/stars.csv";
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), std::streamsize(size));
  }
  starsim::sky::Catalogue c;
  try {
    c = starsim::sky::read_csv_catalogue(path);
  } catch (const starsim::InputError& e) {
    starsim_fuzz::note(e.what());
    return 0;
  }
  starsim_fuzz::note("accepted");
  std::set<std::int64_t> ids;
  for (const auto& s : c.stars) {
    if (!(s.ra_deg >= 0 && s.ra_deg < 360 && std::abs(s.dec_deg) <= 90 && std::isfinite(s.vmag)))
      starsim_fuzz::property_failed("an accepted star is out of range", std::to_string(s.ra_deg));
    if (!ids.insert(s.id).second) starsim_fuzz::property_failed("an accepted id is duplicated", std::to_string(s.id));
  }
  return 0;
}
