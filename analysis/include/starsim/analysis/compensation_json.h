#pragma once
// JSON files of fitted compensation models (nlohmann_json).
//
// One model:
//   { "format": "starsim.compensation_model", "version": 1,
//     "method": "polynomial" | "sine" | "fourier" | "fourier2d" | "integrated",
//     "axis": "x" | "y", "domain": "step" | "position",
//     "convention": "UX = x - floor(x), 0-based, pixel centre at integer",
//     ...method fields (parameters_json(): basis, variable, coefficients, ...),
//     "stats": { FitStats }, "centroider": <opaque>, "scenario": <opaque> }
// A correction set (what `starsim compensate` applies):
//   { "format": "starsim.compensation_set", "version": 1, "convention": ...,
//     "x": <model or null>, "y": <model or null>, "centroider": ..., "scenario": ... }
// Doubles are written with round-trip precision, so a loaded model gives
// bit-identical numbers. Loading validates everything and throws
// starsim::ParamError(key, reason) on an unknown method or format, a missing
// or mistyped field, a coefficient count that does not match the basis, or a
// different sub-pixel convention.
#include "starsim/analysis/compensation.h"

#include <nlohmann/json.hpp>
#include <string_view>

#include <string>

namespace starsim::analysis {

// Caller-supplied context, stored verbatim (null when not given).
struct Provenance {
  nlohmann::json centroider;  // e.g. {"method": "thresholded_cog", "threshold_dn": 40}
  nlohmann::json scenario;    // e.g. the scenario file name or its parsed table
};

nlohmann::json to_json(const CompensationModel& m, const Provenance& prov = {});
nlohmann::json to_json(const CorrectionSet& set, const Provenance& prov = {});

struct LoadedModel {
  ModelPtr model;
  Provenance provenance;
};
struct LoadedSet {
  CorrectionSet set;
  Provenance provenance;
};

LoadedModel model_from_json(const nlohmann::json& j);
// Accepts a correction set or a single position-domain model (which then
// corrects its own axis only).
LoadedSet correction_set_from_json(const nlohmann::json& j);

// Files: pretty-printed JSON. Read errors throw starsim::InputError naming the file.
void save_json_file(const std::string& path, const nlohmann::json& j);
nlohmann::json load_json_file(const std::string& path);
// Parses JSON text (at most kMaxJsonDepth levels deep, core/limits.h);
// InputError "source: reason" on malformed or too deeply nested text.
nlohmann::json parse_json_text(std::string_view text, const std::string& source);

}  // namespace starsim::analysis
