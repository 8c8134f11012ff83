#include "starsim/io/csv.h"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "common.h"
#include "starsim/core/error.h"
#include "starsim/core/limits.h"
#include "starsim/core/run_inputs.h"

namespace fs = std::filesystem;

namespace starsim::io {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

}  // namespace

CsvTable CsvTable::parse(std::string_view text, std::string source) {
  CsvTable t;
  t.source_ = std::move(source);
  auto fail = [&](std::size_t line, const std::string& reason) {
    throw InputError(t.source_ + ":" + std::to_string(line) + ": " + reason);
  };
  if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // UTF-8 BOM

  std::size_t pos = 0, line = 1;
  bool have_header = false;
  while (pos < text.size()) {
    const std::size_t record_line = line;
    // Comment or blank line (only at the start of a record).
    {
      std::size_t e = text.find('\n', pos);
      const std::string_view raw = text.substr(pos, e == std::string_view::npos ? e : e - pos);
      const std::string_view l = trim(raw.size() && raw.back() == '\r' ? raw.substr(0, raw.size() - 1) : raw);
      if (l.empty() || l.front() == '#') {
        if (!l.empty()) t.comments_.emplace_back(trim(l.substr(1)));
        pos = e == std::string_view::npos ? text.size() : e + 1;
        ++line;
        continue;
      }
    }
    // One record: fields up to an unquoted line break or the end of the text.
    std::vector<std::string> fields;
    std::string field;
    bool in_quotes = false, was_quoted = false;
    auto finish = [&] {
      std::string_view v = field;
      if (!was_quoted) {
        if (!v.empty() && v.back() == '\r') v.remove_suffix(1);
        v = trim(v);
      }
      fields.emplace_back(v);
      field.clear();
      was_quoted = false;
    };
    while (true) {
      if (pos >= text.size()) {
        if (in_quotes) fail(record_line, "unterminated quoted field");
        finish();
        break;
      }
      const char c = text[pos++];
      if (in_quotes) {
        if (c == '"' && pos < text.size() && text[pos] == '"') {
          field += '"';
          ++pos;
        } else if (c == '"') {
          in_quotes = false;
        } else {
          if (c == '\n') ++line;
          field += c;
        }
      } else if (c == '"' && !was_quoted && trim(field).empty()) {
        in_quotes = was_quoted = true;
        field.clear();
      } else if (c == ',') {
        finish();
      } else if (c == '\n') {
        ++line;
        finish();
        break;
      } else if (was_quoted) {
        if (c != ' ' && c != '\t' && c != '\r') fail(record_line, "text after a closing quote");
      } else {
        field += c;
      }
    }
    if (!have_header) {
      std::set<std::string_view> seen;
      for (std::size_t i = 0; i < fields.size(); ++i) {
        if (fields[i].empty()) fail(record_line, "header column " + std::to_string(i + 1) + " has no name");
        if (!seen.insert(fields[i]).second) fail(record_line, "header repeats column '" + fields[i] + "'");
      }
      t.columns_ = std::move(fields);
      have_header = true;
    } else {
      if (fields.size() != t.columns_.size())
        fail(record_line, std::to_string(fields.size()) + " fields, but the header has " +
                              std::to_string(t.columns_.size()));
      t.cells_.push_back(std::move(fields));
      t.lines_.push_back(record_line);
    }
  }
  if (!have_header) throw InputError(t.source_ + ": no header row (the table is empty)");
  return t;
}

bool CsvTable::has_column(std::string_view name) const {
  for (const auto& c : columns_)
    if (c == name) return true;
  return false;
}

std::size_t CsvTable::column(std::string_view name) const {
  for (std::size_t i = 0; i < columns_.size(); ++i)
    if (columns_[i] == name) return i;
  std::string list;
  for (const auto& c : columns_) list += (list.empty() ? "" : ", ") + c;
  throw InputError(source_ + ": no column '" + std::string(name) + "' (columns: " + list + ")");
}

double CsvTable::number(std::size_t row, std::size_t col) const {
  double d = 0;
  if (!detail::parse_double(text(row, col), d))
    throw InputError(source_ + ":" + std::to_string(line(row)) + ": column '" + columns_.at(col) + "': '" +
                     text(row, col) + "' is not a number");
  return d;
}

double CsvTable::number_or_nan(std::size_t row, std::size_t col) const {
  return empty(row, col) ? std::nan("") : number(row, col);
}

long long CsvTable::integer_in(std::size_t row, std::size_t col, long long lo, long long hi) const {
  const long long v = integer(row, col);
  if (v < lo || v > hi)
    throw InputError(source_ + ":" + std::to_string(line(row)) + ": column '" + columns_.at(col) + "': " +
                     std::to_string(v) + " is outside " + std::to_string(lo) + ".." + std::to_string(hi));
  return v;
}

long long CsvTable::integer(std::size_t row, std::size_t col) const {
  long long v = 0;
  if (!detail::parse_int64(text(row, col), v))
    throw InputError(source_ + ":" + std::to_string(line(row)) + ": column '" + columns_.at(col) + "': '" +
                     text(row, col) + "' is not an integer");
  return v;
}

std::vector<double> CsvTable::numbers(std::string_view name) const {
  const std::size_t c = column(name);
  std::vector<double> v(rows());
  for (std::size_t r = 0; r < rows(); ++r) v[r] = number(r, c);
  return v;
}

CsvTable read_csv(const fs::path& path) {
  std::string text = read_text_file(path, kMaxCsvBytes, "CSV table");
  note_input(path);
  return CsvTable::parse(text, path.string());
}

std::string csv_field(std::string_view s) {
  // Quoted too: an empty field (a one-column row would read as a blank line)
  // and a leading UTF-8 BOM (the reader strips one at the start of the text).
  const bool quote = s.empty() || s.substr(0, 3) == "\xEF\xBB\xBF" ||
                     s.find_first_of(",\"\r\n") != std::string_view::npos || (!s.empty() && s.front() == '#') ||
                     (!s.empty() && (s.front() == ' ' || s.back() == ' ' || s.front() == '\t' || s.back() == '\t'));
  if (!quote) return std::string(s);
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + '"';
}

}  // namespace starsim::io
