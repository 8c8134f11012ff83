#pragma once
// `starsim compensate MODEL.json CENTROIDS.csv [--out OUT.csv]`: applies a
// fitted position-domain correction to a table of centroids, as a star
// tracker would to every star: x' = x - e_x(frac x, frac y),
// y' = y - e_y(frac y, frac x) (analysis::compensate).
//
// MODEL.json: a correction set (models/correction_METHOD.json of a micro-step
// report) or one position-domain model (models/AXIS_METHOD.json; it corrects
// its own axis only). CENTROIDS.csv: any CSV (io/csv.h) with columns x and y
// (px, 0-based, pixel centre at integer); every other column, comment line
// and the row order are kept, and columns x_corrected, y_corrected are
// appended (shortest round-trip decimals; an existing x_corrected or
// y_corrected column is an error).
#include <string>

namespace starsim::experiments {

// Returns the corrected CSV when out_csv_or_empty is empty (the CLI prints it),
// otherwise writes it atomically there and returns a one-line summary.
// InputError (one line, naming the file) on a missing or malformed file, a
// step-domain model, missing x / y columns or a non-numeric value.
std::string run_compensate(const std::string& model_json, const std::string& centroids_csv,
                           const std::string& out_csv_or_empty);

}  // namespace starsim::experiments
