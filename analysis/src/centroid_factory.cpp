// Centroider settings <-> JSON, and building a centroider from them.
#include "starsim/analysis/centroid_factory.h"

#include <cmath>
#include <limits>
#include <set>

#include "starsim/core/error.h"

namespace starsim::analysis {

using nlohmann::json;

namespace {

json number(double v) {
  if (std::isnan(v)) return nullptr;
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return v;
}

// Reads known keys of one JSON object and rejects the rest.
class Reader {
 public:
  explicit Reader(const json& j, const char* what) : j_(j) {
    if (!j.is_object()) throw ParamError(what, "must be a JSON object");
  }
  void num(const char* key, double& v) {
    if (!take(key)) return;
    const json& x = j_.at(key);
    if (x.is_number()) v = x.get<double>();
    else if (x.is_null()) v = std::numeric_limits<double>::quiet_NaN();
    else if (x == "inf") v = std::numeric_limits<double>::infinity();
    else if (x == "-inf") v = -std::numeric_limits<double>::infinity();
    else throw ParamError(key, "must be a number (or \"inf\", \"-inf\", null)");
  }
  void integer(const char* key, int& v) {
    if (!take(key)) return;
    if (!j_.at(key).is_number_integer()) throw ParamError(key, "must be an integer");
    v = j_.at(key).get<int>();
  }
  void boolean(const char* key, bool& v) {
    if (!take(key)) return;
    if (!j_.at(key).is_boolean()) throw ParamError(key, "must be true or false");
    v = j_.at(key).get<bool>();
  }
  bool str(const char* key, std::string& v) {
    if (!take(key)) return false;
    if (!j_.at(key).is_string()) throw ParamError(key, "must be a string");
    v = j_.at(key).get<std::string>();
    return true;
  }
  const json* object(const char* key) {
    if (!take(key)) return nullptr;
    return &j_.at(key);
  }
  void finish() const {
    for (const auto& item : j_.items())
      if (!seen_.count(item.key())) throw ParamError(item.key(), "unknown key");
  }

 private:
  bool take(const char* key) {
    seen_.insert(key);
    return j_.contains(key);
  }
  const json& j_;
  std::set<std::string> seen_;
};

struct Namer {
  std::string operator()(const ThresholdCogParams&) const { return "threshold_cog"; }
  std::string operator()(const CogParams&) const { return "cog"; }
  std::string operator()(const SquaredCogParams&) const { return "squared_cog"; }
  std::string operator()(const WindowedCogParams&) const { return "windowed_cog"; }
  std::string operator()(const GaussFitParams&) const { return "gauss_fit"; }
};

struct Builder {
  std::unique_ptr<Centroider> operator()(const ThresholdCogParams& p) const {
    return std::make_unique<ThresholdCog>(p);
  }
  std::unique_ptr<Centroider> operator()(const CogParams& p) const { return std::make_unique<Cog>(p); }
  std::unique_ptr<Centroider> operator()(const SquaredCogParams& p) const {
    return std::make_unique<SquaredCog>(p);
  }
  std::unique_ptr<Centroider> operator()(const WindowedCogParams& p) const {
    return std::make_unique<WindowedCog>(p);
  }
  std::unique_ptr<Centroider> operator()(const GaussFitParams& p) const {
    return std::make_unique<GaussFitCentroider>(p);
  }
};

struct Writer {
  json operator()(const ThresholdCogParams& p) const {
    return {{"threshold_dn", number(p.threshold_dn)}, {"noise", to_json(p.noise)}};
  }
  json operator()(const CogParams& p) const {
    return {{"threshold_dn", number(p.threshold_dn)},
            {"background_dn", number(p.background_dn)},
            {"noise", to_json(p.noise)}};
  }
  json operator()(const SquaredCogParams& p) const {
    return {{"threshold_dn", number(p.threshold_dn)}, {"noise", to_json(p.noise)}};
  }
  json operator()(const WindowedCogParams& p) const {
    return {{"sigma_px", number(p.sigma_px)},
            {"background_dn", number(p.background_dn)},
            {"threshold_dn", number(p.threshold_dn)},
            {"noise", to_json(p.noise)},
            {"control",
             {{"convergence_px", number(p.control.convergence_px)},
              {"max_iterations", p.control.max_iterations}}}};
  }
  json operator()(const GaussFitParams& p) const {
    return {{"sigma_mode", to_string(p.sigma_mode)},
            {"sigma_px", number(p.sigma_px)},
            {"fit_background", p.fit_background},
            {"background_dn", number(p.background_dn)},
            {"uncertainty", to_string(p.uncertainty)},
            {"noise", to_json(p.noise)},
            {"control",
             {{"tolerance_px", number(p.control.tolerance_px)},
              {"max_iterations", p.control.max_iterations},
              {"reweight", p.control.reweight}}}};
  }
};

}  // namespace

std::string method_name(const CentroiderParams& p) { return std::visit(Namer{}, p); }

std::unique_ptr<Centroider> make_centroider(const CentroiderParams& p) {
  return std::visit(Builder{}, p);
}

json to_json(const NoiseModel& n) {
  return {{"gain_e_per_dn", number(n.gain_e_per_dn)},
          {"offset_dn", number(n.offset_dn)},
          {"read_noise_dn", number(n.read_noise_dn)},
          {"quantization_dn2", number(n.quantization_dn2)},
          {"saturation_dn", number(n.saturation_dn)}};
}

NoiseModel noise_model_from_json(const json& j) {
  NoiseModel n;
  Reader r(j, "noise");
  r.num("gain_e_per_dn", n.gain_e_per_dn);
  r.num("offset_dn", n.offset_dn);
  r.num("read_noise_dn", n.read_noise_dn);
  r.num("quantization_dn2", n.quantization_dn2);
  r.num("saturation_dn", n.saturation_dn);
  r.finish();
  n.validate();
  return n;
}

json to_json(const CentroiderParams& p) {
  json j = std::visit(Writer{}, p);
  j["method"] = method_name(p);
  return j;
}

CentroiderParams centroider_params_from_json(const json& j) {
  Reader r(j, "centroid");
  std::string method;
  if (!r.str("method", method)) throw ParamError("method", "missing (threshold_cog, cog, ...)");
  NoiseModel noise;
  if (const json* n = r.object("noise")) noise = noise_model_from_json(*n);
  CentroiderParams out;
  if (method == "threshold_cog") {
    ThresholdCogParams p;
    r.num("threshold_dn", p.threshold_dn);
    p.noise = noise;
    out = p;
  } else if (method == "cog") {
    CogParams p;
    r.num("threshold_dn", p.threshold_dn);
    r.num("background_dn", p.background_dn);
    p.noise = noise;
    out = p;
  } else if (method == "squared_cog") {
    SquaredCogParams p;
    r.num("threshold_dn", p.threshold_dn);
    p.noise = noise;
    out = p;
  } else if (method == "windowed_cog") {
    WindowedCogParams p;
    r.num("sigma_px", p.sigma_px);
    r.num("background_dn", p.background_dn);
    r.num("threshold_dn", p.threshold_dn);
    if (const json* c = r.object("control")) {
      Reader rc(*c, "control");
      rc.num("convergence_px", p.control.convergence_px);
      rc.integer("max_iterations", p.control.max_iterations);
      rc.finish();
    }
    p.noise = noise;
    out = p;
  } else if (method == "gauss_fit") {
    GaussFitParams p;
    std::string s;
    if (r.str("sigma_mode", s)) p.sigma_mode = parse_gauss_sigma_mode(s);
    r.num("sigma_px", p.sigma_px);
    r.boolean("fit_background", p.fit_background);
    r.num("background_dn", p.background_dn);
    if (r.str("uncertainty", s)) p.uncertainty = parse_gauss_uncertainty(s);
    if (const json* c = r.object("control")) {
      Reader rc(*c, "control");
      rc.num("tolerance_px", p.control.tolerance_px);
      rc.integer("max_iterations", p.control.max_iterations);
      rc.boolean("reweight", p.control.reweight);
      rc.finish();
    }
    p.noise = noise;
    out = p;
  } else {
    throw ParamError("method", "'" + method +
                                   "' is not one of threshold_cog, cog, squared_cog, windowed_cog, gauss_fit");
  }
  r.finish();
  std::visit([](const auto& p) { p.validate(); }, out);
  return out;
}

}  // namespace starsim::analysis
