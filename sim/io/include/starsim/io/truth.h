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
// | in_frame     | -        | 1 if (x_px, y_px) lies on the frame             |
// |              |          | ([-0.5, W - 0.5) x [-0.5, H - 0.5)), else 0     |
// | flux_in_frame_e | electron | the part of flux_e rendered: on the frame and |
// |              |          | inside the star's render window (100% fill factor) |
//
// CSV: a plain table that astropy's and pandas' default readers load: one
// header row, one row per (frame, star), magnitude empty when NaN, in_frame
// 1 or 0. The convention and units are in the JSON.
// JSON: {"convention": ..., "units": {...}, "rows": [{...}, ...]}, magnitude
// null when NaN, in_frame true/false. Numbers are written in shortest
// round-trip form, so reading gives back exactly the values written.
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
  bool in_frame = true;
  double flux_in_frame_e = 0;  // electrons
  bool operator==(const TruthRow&) const = default;  // NaN != NaN: compare magnitude separately
};

std::string truth_csv(std::span<const TruthRow> rows);
std::string truth_json(std::span<const TruthRow> rows);

// Atomic writes.
void write_truth_csv(const std::filesystem::path& path, std::span<const TruthRow> rows);
void write_truth_json(const std::filesystem::path& path, std::span<const TruthRow> rows);

// Readers (InputError naming the file and the reason: missing file, missing
// column/field, non-numeric value). The CSV reader needs the columns by name,
// in any order; a missing magnitude column means NaN; missing in_frame /
// flux_in_frame_e columns (tables from elsewhere) mean 1 / flux_e.
std::vector<TruthRow> read_truth_csv(const std::filesystem::path& path);
std::vector<TruthRow> read_truth_json(const std::filesystem::path& path);

}  // namespace starsim::io
