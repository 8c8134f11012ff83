#pragma once
// Truth tables: where each star really is in each frame, written next to the
// frames of a run as CSV and JSON.
//
// | column       | unit     | meaning                                         |
// |--------------|----------|-------------------------------------------------|
// | frame        | -        | frame index                                     |
// | star_id      | -        | star identifier                                 |
// | x_px, y_px   | pixel    | true light-centroid position (kPixelConvention) |
// | flux_e       | electron | expected electrons of the star in this frame    |
// | magnitude    | mag      | visual magnitude; NaN if not given              |
// | field_x_deg, field_y_deg | deg | field angle of the star                   |
//
// CSV: a first line "# convention: <kPixelConvention>", a "# units: ..." line,
// the header row, one row per (frame, star); magnitude empty when NaN.
// JSON: {"convention": ..., "units": {...}, "rows": [{...}, ...]}, magnitude
// null when NaN. Numbers are written in shortest round-trip form, so reading
// gives back exactly the values written.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace starsim::io {

struct TruthRow {
  std::int64_t frame = 0;
  std::int64_t star_id = 0;
  double x_px = 0, y_px = 0;  // 0-based pixel, x = column, y = row
  double flux_e = 0;          // electrons
  double magnitude = 0;       // mag; NaN = not given
  double field_x_deg = 0, field_y_deg = 0;
  bool operator==(const TruthRow&) const = default;  // NaN != NaN: compare magnitude separately
};

std::string truth_csv(std::span<const TruthRow> rows);
std::string truth_json(std::span<const TruthRow> rows);

// Atomic writes.
void write_truth_csv(const std::filesystem::path& path, std::span<const TruthRow> rows);
void write_truth_json(const std::filesystem::path& path, std::span<const TruthRow> rows);

// Readers (InputError naming the file and the reason: missing file, missing
// column/field, non-numeric value). The CSV reader needs the columns by name,
// in any order; a missing magnitude column means NaN.
std::vector<TruthRow> read_truth_csv(const std::filesystem::path& path);
std::vector<TruthRow> read_truth_json(const std::filesystem::path& path);

}  // namespace starsim::io
