#pragma once
// Building a centroider from settings, and saving those settings (so that a
// compensation model can record how its centroids were measured).
//
// JSON form: {"method": "threshold_cog" | "cog" | "squared_cog" | "windowed_cog"
// | "gauss_fit", <the method's parameter keys>, "noise": {<NoiseModel keys>},
// "control": {<accuracy knobs>}}. Keys equal the Params field names; missing
// keys keep their defaults; an unknown key throws ParamError(key, "unknown key").
// Infinite thresholds are written as the strings "-inf" / "inf" (JSON has no inf).
#include <memory>
#include <string>
#include <variant>

#include <nlohmann/json.hpp>

#include "starsim/analysis/centroid.h"
#include "starsim/analysis/centroid_cog.h"
#include "starsim/analysis/centroid_gauss_fit.h"
#include "starsim/analysis/centroid_squared_cog.h"
#include "starsim/analysis/centroid_threshold_cog.h"
#include "starsim/analysis/centroid_windowed.h"

namespace starsim::analysis {

using CentroiderParams = std::variant<ThresholdCogParams, CogParams, SquaredCogParams,
                                      WindowedCogParams, GaussFitParams>;

// "threshold_cog", "cog", "squared_cog", "windowed_cog" or "gauss_fit".
std::string method_name(const CentroiderParams& p);

// Validates and builds; throws ParamError.
std::unique_ptr<Centroider> make_centroider(const CentroiderParams& p);

nlohmann::json to_json(const CentroiderParams& p);
// Throws ParamError("method", ...) for an unknown method, ParamError(key, ...)
// for unknown keys or values of the wrong type, and whatever validate() throws.
CentroiderParams centroider_params_from_json(const nlohmann::json& j);

nlohmann::json to_json(const NoiseModel& n);
NoiseModel noise_model_from_json(const nlohmann::json& j);

}  // namespace starsim::analysis
