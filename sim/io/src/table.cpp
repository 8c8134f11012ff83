// Result tables (table.h): JSON and CSV round trips.
#include "starsim/io/table.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace starsim::io {

namespace {

bool matches(const Cell& c, ColumnType t) {
  switch (t) {
    case ColumnType::Text: return std::holds_alternative<std::string>(c);
    case ColumnType::Integer: return std::holds_alternative<std::int64_t>(c);
    case ColumnType::Real: return std::holds_alternative<double>(c);
  }
  return false;
}

ColumnType parse_type(const std::string& s, const std::string& what) {
  if (s == "text") return ColumnType::Text;
  if (s == "integer") return ColumnType::Integer;
  if (s == "real") return ColumnType::Real;
  throw std::runtime_error(what + ": unknown column type '" + s + "'");
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

// Splits CSV text into records of fields (RFC 4180 quoting).
std::vector<std::vector<std::string>> csv_records(const std::string& text, const std::string& what) {
  std::vector<std::vector<std::string>> out;
  std::vector<std::string> rec;
  std::string field;
  bool quoted = false, any = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') field += '"', ++i;
      else if (c == '"') quoted = false;
      else field += c;
    } else if (c == '"') {
      quoted = true;
      any = true;
    } else if (c == ',') {
      rec.push_back(std::move(field));
      field.clear();
      any = true;
    } else if (c == '\n' || c == '\r') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      rec.push_back(std::move(field));
      field.clear();
      out.push_back(std::move(rec));
      rec.clear();
      any = false;
    } else {
      field += c;
      any = true;
    }
  }
  if (quoted) throw std::runtime_error(what + ": unterminated quoted field");
  if (any || !field.empty()) {
    rec.push_back(std::move(field));
    out.push_back(std::move(rec));
  }
  return out;
}

double parse_real(const std::string& s, const std::string& what) {
  if (s.empty() || s == "nan") return std::numeric_limits<double>::quiet_NaN();
  if (s == "inf") return std::numeric_limits<double>::infinity();
  if (s == "-inf") return -std::numeric_limits<double>::infinity();
  double v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) throw std::runtime_error(what + ": '" + s + "' is not a number");
  return v;
}

std::int64_t parse_integer(const std::string& s, const std::string& what) {
  std::int64_t v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || r.ec != std::errc() || r.ptr != s.data() + s.size())
    throw std::runtime_error(what + ": '" + s + "' is not an integer");
  return v;
}

}  // namespace

std::string round_trip(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

const char* type_name(ColumnType t) {
  switch (t) {
    case ColumnType::Text: return "text";
    case ColumnType::Integer: return "integer";
    case ColumnType::Real: return "real";
  }
  return "?";
}

Table::Table(std::string name, std::vector<Column> columns) : name_(std::move(name)), columns_(std::move(columns)) {}

std::size_t Table::column(const std::string& name) const {
  for (std::size_t i = 0; i < columns_.size(); ++i)
    if (columns_[i].name == name) return i;
  throw std::out_of_range("table '" + name_ + "' has no column '" + name + "'");
}

bool Table::has_column(const std::string& name) const {
  for (const auto& c : columns_)
    if (c.name == name) return true;
  return false;
}

void Table::add_row(std::vector<Cell> row) {
  if (row.size() != columns_.size())
    throw std::invalid_argument("table '" + name_ + "': a row of " + std::to_string(row.size()) + " cells for " +
                                std::to_string(columns_.size()) + " columns");
  for (std::size_t i = 0; i < row.size(); ++i)
    if (!matches(row[i], columns_[i].type))
      throw std::invalid_argument("table '" + name_ + "': column '" + columns_[i].name + "' takes " +
                                  type_name(columns_[i].type) + " values");
  rows_.push_back(std::move(row));
}

const std::string& Table::text(std::size_t r, std::size_t c) const { return std::get<std::string>(rows_[r][c]); }
std::int64_t Table::integer(std::size_t r, std::size_t c) const { return std::get<std::int64_t>(rows_[r][c]); }
double Table::real(std::size_t r, std::size_t c) const { return std::get<double>(rows_[r][c]); }

nlohmann::json Table::to_json() const {
  nlohmann::json cols = nlohmann::json::array();
  for (std::size_t c = 0; c < columns_.size(); ++c) {
    nlohmann::json values = nlohmann::json::array();
    for (const auto& row : rows_) {
      const Cell& v = row[c];
      if (const auto* d = std::get_if<double>(&v)) {
        if (std::isfinite(*d)) values.push_back(*d);
        else values.push_back(nullptr);  // JSON has no NaN / inf
      } else if (const auto* i = std::get_if<std::int64_t>(&v)) {
        values.push_back(*i);
      } else {
        values.push_back(std::get<std::string>(v));
      }
    }
    cols.push_back({{"name", columns_[c].name},
                    {"unit", columns_[c].unit},
                    {"type", type_name(columns_[c].type)},
                    {"values", std::move(values)}});
  }
  return {{"name", name_}, {"columns", std::move(cols)}};
}

Table Table::from_json(const nlohmann::json& j, const std::string& what) {
  try {
    Table t;
    t.name_ = j.at("name").get<std::string>();
    const auto& cols = j.at("columns");
    if (!cols.is_array()) throw std::runtime_error("'columns' is not an array");
    std::size_t n = 0;
    std::vector<const nlohmann::json*> values;
    for (const auto& c : cols) {
      Column col{c.at("name").get<std::string>(), c.at("unit").get<std::string>(),
                 parse_type(c.at("type").get<std::string>(), what)};
      const auto& v = c.at("values");
      if (!v.is_array()) throw std::runtime_error("column '" + col.name + "': 'values' is not an array");
      if (!values.empty() && v.size() != n) throw std::runtime_error("column '" + col.name + "' has another length");
      n = v.size();
      values.push_back(&v);
      t.columns_.push_back(std::move(col));
    }
    for (std::size_t r = 0; r < n; ++r) {
      std::vector<Cell> row;
      row.reserve(t.columns_.size());
      for (std::size_t c = 0; c < t.columns_.size(); ++c) {
        const auto& v = (*values[c])[r];
        switch (t.columns_[c].type) {
          case ColumnType::Text: row.emplace_back(v.get<std::string>()); break;
          case ColumnType::Integer: row.emplace_back(v.get<std::int64_t>()); break;
          case ColumnType::Real:
            row.emplace_back(v.is_null() ? std::numeric_limits<double>::quiet_NaN() : v.get<double>());
            break;
        }
      }
      t.rows_.push_back(std::move(row));
    }
    return t;
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(what + ": not a result table: " + e.what());
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    if (m.rfind(what, 0) == 0) throw;
    throw std::runtime_error(what + ": " + m);
  }
}

std::string Table::to_csv() const {
  std::string o;
  for (std::size_t c = 0; c < columns_.size(); ++c) {
    if (c) o += ',';
    o += csv_field(columns_[c].name);
  }
  o += "\n";
  for (const auto& row : rows_) {
    for (std::size_t c = 0; c < row.size(); ++c) {
      if (c) o += ",";
      if (const auto* d = std::get_if<double>(&row[c])) o += std::isnan(*d) ? std::string() : round_trip(*d);
      else if (const auto* i = std::get_if<std::int64_t>(&row[c])) o += std::to_string(*i);
      else o += csv_field(std::get<std::string>(row[c]));
    }
    o += "\n";
  }
  return o;
}

Table Table::from_csv(const std::string& text, const std::string& name, const std::vector<Column>& schema,
                      const std::string& what) {
  const auto recs = csv_records(text, what);
  if (recs.empty()) throw std::runtime_error(what + ": empty (no header line)");
  if (recs[0].size() != schema.size()) throw std::runtime_error(what + ": the header does not match the table's columns");
  for (std::size_t c = 0; c < schema.size(); ++c)
    if (recs[0][c] != schema[c].name)
      throw std::runtime_error(what + ": column " + std::to_string(c + 1) + " is '" + recs[0][c] + "', expected '" +
                               schema[c].name + "'");
  Table t(name, schema);
  for (std::size_t r = 1; r < recs.size(); ++r) {
    const std::string at = what + ":" + std::to_string(r + 1);
    if (recs[r].size() != schema.size())
      throw std::runtime_error(at + ": " + std::to_string(recs[r].size()) + " fields, expected " +
                               std::to_string(schema.size()));
    std::vector<Cell> row;
    for (std::size_t c = 0; c < schema.size(); ++c) {
      switch (schema[c].type) {
        case ColumnType::Text: row.emplace_back(recs[r][c]); break;
        case ColumnType::Integer: row.emplace_back(parse_integer(recs[r][c], at)); break;
        case ColumnType::Real: row.emplace_back(parse_real(recs[r][c], at)); break;
      }
    }
    t.rows_.push_back(std::move(row));
  }
  return t;
}

bool Table::operator==(const Table& o) const {
  if (name_ != o.name_ || columns_.size() != o.columns_.size() || rows_.size() != o.rows_.size()) return false;
  for (std::size_t c = 0; c < columns_.size(); ++c)
    if (columns_[c].name != o.columns_[c].name || columns_[c].unit != o.columns_[c].unit ||
        columns_[c].type != o.columns_[c].type)
      return false;
  for (std::size_t r = 0; r < rows_.size(); ++r)
    for (std::size_t c = 0; c < columns_.size(); ++c) {
      const Cell &a = rows_[r][c], &b = o.rows_[r][c];
      if (const auto* x = std::get_if<double>(&a)) {
        const double y = std::get<double>(b);
        if (!(std::isnan(*x) && std::isnan(y)) && !(*x == y && std::signbit(*x) == std::signbit(y))) return false;
      } else if (a != b) {
        return false;
      }
    }
  return true;
}

}  // namespace starsim::io
