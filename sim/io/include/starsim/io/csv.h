#pragma once
// A small CSV table reader (RFC 4180 quoting) for tables that come from
// outside: commanded turntable angles, centroid lists, truth tables.
// Format: optional '#' comment lines and blank lines (skipped anywhere), one
// header row of column names, then rows with the same number of fields.
// Fields are trimmed of surrounding blanks unless quoted; "" inside quotes is
// a quote; CRLF line ends are accepted. Cells are kept as text and parsed on
// request, so a column may hold numbers or strings.
// Errors are InputError "file:line: reason".
#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace starsim::io {

class CsvTable {
 public:
  // Parses `text`; `source` names it in error messages (usually the file).
  static CsvTable parse(std::string_view text, std::string source);

  const std::string& source() const { return source_; }
  const std::vector<std::string>& columns() const { return columns_; }
  const std::vector<std::string>& comments() const { return comments_; }  // without the '#'
  std::size_t rows() const { return cells_.size(); }

  bool has_column(std::string_view name) const;
  // Index of column `name`; InputError "file: no column 'name' (columns: ...)".
  std::size_t column(std::string_view name) const;

  const std::string& text(std::size_t row, std::size_t col) const { return cells_.at(row).at(col); }
  bool empty(std::size_t row, std::size_t col) const { return text(row, col).empty(); }
  // Numeric cell; InputError "file:line: column 'c': 'abc' is not a number".
  // "nan" and "inf" are accepted; an empty cell is an error.
  double number(std::size_t row, std::size_t col) const;
  // As number(), but an empty cell gives NaN.
  double number_or_nan(std::size_t row, std::size_t col) const;
  // Integer cell (no fraction); InputError otherwise.
  long long integer(std::size_t row, std::size_t col) const;
  // Integer cell in [lo, hi]; InputError "file:line: column 'c': v is outside lo..hi".
  long long integer_in(std::size_t row, std::size_t col, long long lo, long long hi) const;
  // A whole numeric column by name.
  std::vector<double> numbers(std::string_view name) const;
  // Source line number (1-based) of a data row, for messages.
  std::size_t line(std::size_t row) const { return lines_.at(row); }

 private:
  std::string source_;
  std::vector<std::string> columns_, comments_;
  std::vector<std::vector<std::string>> cells_;
  std::vector<std::size_t> lines_;
};

// Reads and parses a CSV file; InputError naming the file if it is missing,
// not a regular file, or larger than kMaxCsvBytes (core/limits.h).
CsvTable read_csv(const std::filesystem::path& path);

// A CSV field, quoted if it is empty or contains a comma, quote, '#' at the
// start, surrounding blanks, a line break or a leading UTF-8 BOM.
std::string csv_field(std::string_view s);

}  // namespace starsim::io
