#include "starsim/io/truth.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common.h"
#include "starsim/core/limits.h"
#include "starsim/core/run_inputs.h"
#include "starsim/io/csv.h"
#include "starsim/io/frame.h"
#include "starsim/io/output_dir.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace starsim::io {
namespace {

constexpr const char* kColumns[] = {"frame",       "star_id",     "x_px",     "y_px",           "flux_e",
                                    "magnitude",   "field_x_deg", "field_y_deg", "in_frame", "flux_in_frame_e"};
constexpr const char* kUnits[] = {"-", "-", "pixel", "pixel", "electron", "mag", "deg", "deg", "-", "electron"};

}  // namespace

std::string truth_csv(std::span<const TruthRow> rows) {
  std::string s;
  for (std::size_t i = 0; i < std::size(kColumns); ++i) s += std::string(i ? "," : "") + kColumns[i];
  s += '\n';
  using detail::format_double;
  for (const auto& r : rows) {
    s += std::to_string(r.frame) + ',' + std::to_string(r.star_id) + ',' + format_double(r.x_px) + ',' +
         format_double(r.y_px) + ',' + format_double(r.flux_e) + ',' +
         (std::isnan(r.magnitude) ? std::string() : format_double(r.magnitude)) + ',' +
         format_double(r.field_x_deg) + ',' + format_double(r.field_y_deg) + ',' + (r.in_frame ? '1' : '0') + ',' +
         format_double(r.flux_in_frame_e) + '\n';
  }
  return s;
}

std::string truth_json(std::span<const TruthRow> rows) {
  json j;
  j["convention"] = kPixelConvention;
  json units = json::object();
  for (std::size_t i = 0; i < std::size(kColumns); ++i) units[kColumns[i]] = kUnits[i];
  j["units"] = units;
  json arr = json::array();
  for (const auto& r : rows) {
    arr.push_back({{"frame", r.frame},
                   {"star_id", r.star_id},
                   {"x_px", r.x_px},
                   {"y_px", r.y_px},
                   {"flux_e", r.flux_e},
                   {"magnitude", std::isnan(r.magnitude) ? json(nullptr) : json(r.magnitude)},
                   {"field_x_deg", r.field_x_deg},
                   {"field_y_deg", r.field_y_deg},
                   {"in_frame", r.in_frame},
                   {"flux_in_frame_e", r.flux_in_frame_e}});
  }
  j["rows"] = std::move(arr);
  return j.dump(1) + "\n";
}

void write_truth_csv(const fs::path& path, std::span<const TruthRow> rows) { write_text_atomic(path, truth_csv(rows)); }

void write_truth_json(const fs::path& path, std::span<const TruthRow> rows) { write_text_atomic(path, truth_json(rows)); }

std::vector<TruthRow> read_truth_csv(const fs::path& path) {
  const CsvTable t = read_csv(path);
  const std::size_t cf = t.column("frame"), cs = t.column("star_id"), cx = t.column("x_px"), cy = t.column("y_px"),
                    cfl = t.column("flux_e"), cfx = t.column("field_x_deg"), cfy = t.column("field_y_deg");
  const bool has_mag = t.has_column("magnitude"), has_in = t.has_column("in_frame"),
             has_fin = t.has_column("flux_in_frame_e");
  const std::size_t cm = has_mag ? t.column("magnitude") : 0, ci = has_in ? t.column("in_frame") : 0,
                    cfin = has_fin ? t.column("flux_in_frame_e") : 0;
  std::vector<TruthRow> rows(t.rows());
  for (std::size_t i = 0; i < t.rows(); ++i) {
    TruthRow& r = rows[i];
    r.frame = t.integer(i, cf);
    r.star_id = t.integer(i, cs);
    r.x_px = t.number(i, cx);
    r.y_px = t.number(i, cy);
    r.flux_e = t.number(i, cfl);
    r.magnitude = has_mag ? t.number_or_nan(i, cm) : std::nan("");
    r.field_x_deg = t.number(i, cfx);
    r.field_y_deg = t.number(i, cfy);
    r.in_frame = has_in ? t.integer_in(i, ci, 0, 1) == 1 : true;
    r.flux_in_frame_e = has_fin ? t.number(i, cfin) : r.flux_e;
  }
  return rows;
}

std::vector<TruthRow> read_truth_json(const fs::path& path) {
  const std::string text = read_text_file(path, kMaxJsonBytes, "truth table");
  note_input(path);
  check_json_nesting(text, path.string());
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    detail::fail(path, std::string("not valid JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains("rows") || !j["rows"].is_array()) detail::fail(path, "no \"rows\" array");
  std::vector<TruthRow> rows;
  std::size_t i = 0;
  for (const auto& o : j["rows"]) {
    auto where = [&](const char* k) { return "rows[" + std::to_string(i) + "]." + k; };
    auto num = [&](const char* k, bool nullable) -> double {
      if (!o.is_object() || !o.contains(k)) {
        if (nullable) return std::nan("");
        detail::fail(path, where(k) + " is missing");
      }
      const json& v = o[k];
      if (v.is_null() && nullable) return std::nan("");
      if (!v.is_number()) detail::fail(path, where(k) + " is not a number");
      return v.get<double>();
    };
    auto integer = [&](const char* k) -> std::int64_t {
      if (!o.is_object() || !o.contains(k)) detail::fail(path, where(k) + " is missing");
      if (!o[k].is_number_integer()) detail::fail(path, where(k) + " is not an integer");
      return o[k].get<std::int64_t>();
    };
    TruthRow r;
    r.frame = integer("frame");
    r.star_id = integer("star_id");
    r.x_px = num("x_px", false);
    r.y_px = num("y_px", false);
    r.flux_e = num("flux_e", false);
    r.magnitude = num("magnitude", true);
    r.field_x_deg = num("field_x_deg", false);
    r.field_y_deg = num("field_y_deg", false);
    if (o.contains("in_frame")) {
      if (!o["in_frame"].is_boolean()) detail::fail(path, where("in_frame") + " is not true or false");
      r.in_frame = o["in_frame"].get<bool>();
    }
    r.flux_in_frame_e = o.contains("flux_in_frame_e") ? num("flux_in_frame_e", false) : r.flux_e;
    rows.push_back(r);
    ++i;
  }
  return rows;
}

}  // namespace starsim::io
