#pragma once
// Result tables: a named table of typed columns with units, the form study
// results take (sweep points, collected metrics, findings), so that
// reporters and later commands read numbers, never Markdown.
//
// Round trips, exact (a value read back is the same double, bit for bit):
//  - JSON, column-oriented (numpy-friendly):
//      {"name": N, "columns": [{"name", "unit", "type", "values": [...]}, ...]}
//    type "text" | "integer" | "real"; a real that is not finite is null
//    (read back as NaN).
//  - CSV: one header line of column names, then rows; reals in the shortest
//    decimal that reads back exactly, NaN as an empty field; text quoted when
//    it holds ',', '"' or a line break. Reading CSV needs the schema (column
//    names and types); the header must match it.
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

namespace starsim::io {

enum class ColumnType { Text, Integer, Real };

struct Column {
  std::string name;
  std::string unit;  // "px", "deg", "" (dimensionless), ...
  ColumnType type = ColumnType::Real;
};

using Cell = std::variant<std::string, std::int64_t, double>;

class Table {
 public:
  Table() = default;
  Table(std::string name, std::vector<Column> columns);

  const std::string& name() const { return name_; }
  const std::vector<Column>& columns() const { return columns_; }
  std::size_t rows() const { return rows_.size(); }
  // Index of a column; std::out_of_range if absent.
  std::size_t column(const std::string& name) const;
  bool has_column(const std::string& name) const;

  // Appends a row; std::invalid_argument on a wrong length or cell type.
  void add_row(std::vector<Cell> row);
  const std::vector<Cell>& row(std::size_t i) const { return rows_[i]; }

  const std::string& text(std::size_t row, std::size_t col) const;
  std::int64_t integer(std::size_t row, std::size_t col) const;
  double real(std::size_t row, std::size_t col) const;

  nlohmann::json to_json() const;
  std::string to_csv() const;
  // std::runtime_error naming `what` (a file) and the column on bad input.
  static Table from_json(const nlohmann::json& j, const std::string& what);
  static Table from_csv(const std::string& text, const std::string& name, const std::vector<Column>& schema,
                        const std::string& what);

  bool operator==(const Table& o) const;

 private:
  std::string name_;
  std::vector<Column> columns_;
  std::vector<std::vector<Cell>> rows_;
};

const char* type_name(ColumnType t);

// Shortest decimal that reads back as the same double ("nan", "inf" for non-finite).
std::string round_trip(double v);

}  // namespace starsim::io
