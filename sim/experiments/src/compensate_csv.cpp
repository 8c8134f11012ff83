// starsim compensate (compensate.h).
#include "starsim/experiments/compensate.h"

#include <sstream>
#include <utility>

#include "starsim/analysis/compensation_json.h"
#include "starsim/core/error.h"
#include "starsim/core/run_inputs.h"
#include "starsim/io/csv.h"
#include "starsim/io/output_dir.h"
#include "text_util.h"

namespace starsim::experiments {

std::string run_compensate(const std::string& model_json, const std::string& centroids_csv,
                           const std::string& out_csv) {
  analysis::LoadedSet loaded;
  try {
    loaded = analysis::correction_set_from_json(analysis::load_json_file(model_json));
  } catch (const ParamError& e) {
    throw InputError(model_json + ": key '" + e.key() + "': " + e.reason());
  } catch (const nlohmann::json::exception& e) {
    throw InputError(model_json + ": " + e.what());
  }
  const io::CsvTable t = io::read_csv(centroids_csv);
  const std::size_t cx = t.column("x"), cy = t.column("y");
  for (const char* c : {"x_corrected", "y_corrected"})
    if (t.has_column(c)) throw InputError(centroids_csv + ": already has a column '" + c + "'");
  std::vector<analysis::Point2> pts(t.rows());
  for (std::size_t i = 0; i < t.rows(); ++i) {
    pts[i] = {t.number(i, cx), t.number(i, cy)};
    if (!std::isfinite(pts[i].x) || !std::isfinite(pts[i].y))
      throw InputError(centroids_csv + ":" + std::to_string(t.line(i)) + ": x and y must be finite");
    // A centroid lies on a frame of at most 65536 px per side (0-based, pixel centres at integers).
    for (const auto& [name, v] : {std::pair{"x", pts[i].x}, std::pair{"y", pts[i].y}})
      if (v < -0.5 || v > 65535.5)
        throw InputError(centroids_csv + ":" + std::to_string(t.line(i)) + ": column '" + name + "': " +
                         detail::round_trip(v) + " px is off any frame (-0.5 .. 65535.5 px)");
  }
  if (!out_csv.empty()) refuse_input_as_output(out_csv, "--out");  // the model and the table are read
  std::vector<analysis::Point2> corr;
  try {
    corr = analysis::compensate(loaded.set, pts);
  } catch (const ParamError& e) {
    throw InputError(model_json + ": key '" + e.key() + "': " + e.reason());
  }
  std::ostringstream o;
  for (const auto& c : t.comments()) o << '#' << c << '\n';
  for (std::size_t k = 0; k < t.columns().size(); ++k) o << (k ? "," : "") << io::csv_field(t.columns()[k]);
  o << ",x_corrected,y_corrected\n";
  for (std::size_t i = 0; i < t.rows(); ++i) {
    for (std::size_t k = 0; k < t.columns().size(); ++k) o << (k ? "," : "") << io::csv_field(t.text(i, k));
    o << ',' << detail::round_trip(corr[i].x) << ',' << detail::round_trip(corr[i].y) << '\n';
  }
  if (out_csv.empty()) return o.str();
  io::write_text_atomic(out_csv, o.str());
  return "corrected " + std::to_string(t.rows()) + " centroids with " + model_json + " -> " + out_csv + "\n";
}

}  // namespace starsim::experiments
