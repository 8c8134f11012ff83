// libFuzzer target: the CSV reader, starsim::io::CsvTable::parse (RFC 4180
// quoting, '#' comments, blank lines, CRLF, UTF-8 BOM).
//
// Every cell of a parsed table is read as number(), integer() and
// number_or_nan(); expected failures are starsim::InputError. Any other
// exception (std::out_of_range from .at() included), crash, sanitizer report
// or hang is a finding.
//
// Round trip: writing the table back with io::csv_field (header, then rows)
// and parsing that must give the same columns and cells (regressions/fuzz_csv
// holds the two inputs that once broke it: a one-column row with an empty
// value, and a header field starting with a UTF-8 BOM).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_common.h"
#include "starsim/core/error.h"
#include "starsim/io/csv.h"

namespace {

std::string write_row(const std::vector<std::string>& fields) {
  std::string out;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (i) out += ',';
    out += starsim::io::csv_field(fields[i]);
  }
  return out + '\n';
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  using starsim::io::CsvTable;
  CsvTable t;
  try {
    t = CsvTable::parse(text, "fuzz.csv");
  } catch (const starsim::InputError& e) {
    starsim_fuzz::note(e.what());
    return 0;
  }
  starsim_fuzz::note("accepted");
  const std::size_t cols = t.columns().size();
  for (std::size_t r = 0; r < t.rows(); ++r) {
    (void)t.line(r);
    for (std::size_t c = 0; c < cols; ++c) {
      try {
        const double d = t.number(r, c);
        (void)d;
      } catch (const starsim::InputError&) {
      }
      try {
        const long long i = t.integer(r, c);
        (void)i;
      } catch (const starsim::InputError&) {
      }
      try {
        const double d = t.number_or_nan(r, c);
        if (t.empty(r, c) && !std::isnan(d))
          starsim_fuzz::property_failed("number_or_nan of an empty cell is not NaN", std::to_string(d));
      } catch (const starsim::InputError&) {
        if (t.empty(r, c)) starsim_fuzz::property_failed("number_or_nan threw on an empty cell", "");
      }
    }
  }
  // Lookups by name (linear in the columns: the first 64 only, so that the
  // target itself stays linear in the input).
  for (std::size_t c = 0; c < cols && c < 64; ++c) {
    const std::string& name = t.columns()[c];
    if (!t.has_column(name) || t.column(name) != c)
      starsim_fuzz::property_failed("column(name) does not find its header column", name);
    try {
      (void)t.numbers(name);
    } catch (const starsim::InputError&) {
    }
  }
  try {
    (void)t.column("\x01no such column");
  } catch (const starsim::InputError&) {
  }

  // Round trip through csv_field.
  std::string again = write_row(t.columns());
  for (std::size_t r = 0; r < t.rows(); ++r) {
    std::vector<std::string> row;
    for (std::size_t c = 0; c < cols; ++c) row.push_back(t.text(r, c));
    again += write_row(row);
  }
  CsvTable u;
  try {
    u = CsvTable::parse(again, "again.csv");
  } catch (const starsim::InputError& e) {
    starsim_fuzz::property_failed("csv_field output does not parse", std::string(e.what()) + "\n" + again);
  }
  if (u.columns() != t.columns()) starsim_fuzz::property_failed("round trip changed the header", again);
  if (u.rows() != t.rows()) starsim_fuzz::property_failed("round trip changed the number of rows", again);
  for (std::size_t r = 0; r < t.rows(); ++r)
    for (std::size_t c = 0; c < cols; ++c)
      if (u.text(r, c) != t.text(r, c))
        starsim_fuzz::property_failed("round trip changed a cell",
                                      "'" + t.text(r, c) + "' -> '" + u.text(r, c) + "'\n" + again);
  return 0;
}
