// JSON save/load of compensation models: round trips give identical numbers,
// bad files give one-line ParamErrors naming the field.
#include "starsim/analysis/compensation_fourier2d.h"
#include "starsim/analysis/compensation_integrated.h"
#include "starsim/analysis/compensation_json.h"
#include "starsim/analysis/compensation_metrics.h"
#include "starsim/analysis/compensation_series.h"
#include "starsim/core/error.h"
#include "test_compensation_synth.h"

#include <catch2/catch.hpp>

#include <cstdio>
#include <string>
#include <vector>

using namespace starsim::analysis;
using namespace starsim::analysis::test;
using starsim::ParamError;
using json = nlohmann::json;

namespace {

std::vector<AxisSeries> calibration() {
  const Bias2D bias = [](double u, double v) {
    return (0.03 + 0.02 * std::cos(2 * kPi * v)) * std::sin(2 * kPi * u);
  };
  std::vector<AxisSeries> cal;
  for (int k = 0; k < 4; ++k)
    cal.push_back(analyse(synth_run(bias, 1000.1 + 0.011 * k, 500.0 + 0.25 * k, 1e-4, 5 + k)));
  return cal;
}

std::vector<ModelPtr> all_models(const std::vector<AxisSeries>& cal) {
  SeriesFitParams poly, sine, four;
  sine.method = "sine";
  four.method = "fourier";
  four.harmonics = 4;
  auto step_poly = fit_step_model(cal[0], poly);
  IntegrationParams ip;
  ip.constant = "calibration";
  return {step_poly,
          fit_step_model(cal[0], sine),
          fit_step_model(cal[0], four),
          fit_position_model(cal, poly),
          fit_position_model(cal, sine),
          fit_position_model(cal, four),
          integrate_step_model(step_poly, ip, &cal[0]),
          integrate_step_model(fit_step_model(cal[0], four), {}),
          fit_fourier2d(cal, {})};
}

std::string key_of(const json& j) {
  try {
    model_from_json(j);
  } catch (const ParamError& e) {
    return e.key();
  }
  return "<no ParamError>";
}

}  // namespace

TEST_CASE("a model saved to JSON and loaded gives identical numbers to the in-memory model",
          "[compensation][json]") {
  const std::vector<AxisSeries> cal = calibration();
  const AxisSeries val = analyse(synth_run(
      [](double u, double v) {
        return (0.03 + 0.02 * std::cos(2 * kPi * v)) * std::sin(2 * kPi * u);
      },
      1300.37, 700.6, 1e-4, 99));
  Provenance prov;
  prov.centroider = {{"method", "thresholded_cog"}, {"threshold_dn", 40}};
  prov.scenario = "scenarios/paper/hu2017_centre.toml";
  for (const ModelPtr& m : all_models(cal)) {
    INFO("method " << m->method() << ", domain " << domain_name(m->domain()));
    const std::string text = to_json(*m, prov).dump(2);  // as written to a file
    const LoadedModel back = model_from_json(json::parse(text));
    REQUIRE(back.model->method() == m->method());
    CHECK(back.model->axis() == m->axis());
    CHECK(back.model->domain() == m->domain());
    CHECK(back.provenance.centroider == prov.centroider);
    CHECK(back.provenance.scenario == prov.scenario);
    CHECK(back.model->stats().points == m->stats().points);
    CHECK(back.model->stats().rms_residual == m->stats().rms_residual);
    for (double u = 0.0; u < 1.0; u += 0.0137)
      for (double v : {0.0, 0.3, 0.77}) REQUIRE(back.model->evaluate(u, v) == m->evaluate(u, v));
    const RunMetrics a = evaluate(*m, val), b = evaluate(*back.model, val);
    CHECK(a.step.std_after == b.step.std_after);
    CHECK((a.position.rms_after == b.position.rms_after || std::isnan(a.position.rms_after)));
    // Saving the loaded model again reproduces the file.
    CHECK(to_json(*back.model, back.provenance).dump(2) == text);
  }
}

TEST_CASE("a correction set round-trips through a file and applies identically",
          "[compensation][json]") {
  const std::vector<AxisSeries> cal = calibration();
  SeriesFitParams four;
  four.method = "fourier";
  four.harmonics = 4;
  // A y model from a y run of the same bias.
  AxisRun ry = synth_run(one_d(cog_series(0.3)), 600.2, 40.0, 1e-4, 3, kStep, kPositions, Axis::Y);
  CorrectionSet set;
  set.x = fit_fourier2d(cal, {});
  set.y = fit_position_model(analyse(ry), four);
  const std::string path = std::string(STARSIM_BINARY_DIR) + "/test_compensation_set.json";
  Provenance prov;
  prov.centroider = {{"method", "cog"}};
  prov.scenario = "centre.toml";
  save_json_file(path, to_json(set, prov));
  const LoadedSet back = correction_set_from_json(load_json_file(path));
  std::remove(path.c_str());
  CHECK(back.provenance.scenario == "centre.toml");
  std::vector<Point2> pts;
  for (int i = 0; i < 40; ++i) pts.push_back({100.0 + 0.173 * i, 200.0 + 0.311 * i});
  const auto a = compensate(set, pts), b = compensate(back.set, pts);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    CHECK(a[i].x == b[i].x);
    CHECK(a[i].y == b[i].y);
  }
  // A single position model file loads as a set correcting its own axis only.
  const LoadedSet single = correction_set_from_json(to_json(*set.y));
  CHECK(!single.set.x);
  REQUIRE(single.set.y);
  CHECK(single.set.y->evaluate(0.3) == set.y->evaluate(0.3));
}

TEST_CASE("loading rejects unknown methods, missing fields and inconsistent files",
          "[compensation][json]") {
  const std::vector<AxisSeries> cal = calibration();
  SeriesFitParams poly;
  const json good = to_json(*fit_step_model(cal[0], poly));
  REQUIRE(key_of(good) == "<no ParamError>");

  json j = good;
  j["method"] = "wavelet";
  CHECK(key_of(j) == "method");
  try {
    model_from_json(j);
  } catch (const ParamError& e) {
    CHECK_THAT(std::string(e.what()), Catch::Contains("unknown compensation method 'wavelet'"));
  }
  j = good;
  j.erase("coefficients");
  CHECK(key_of(j) == "coefficients");
  j = good;
  j["coefficients"].push_back(1.0);  // 9 coefficients for order 7
  CHECK(key_of(j) == "coefficients");
  j = good;
  j["coefficients"][2] = "x";
  CHECK(key_of(j) == "coefficients");
  j = good;
  j["order"] = 7.5;
  CHECK(key_of(j) == "order");
  j = good;
  j["axis"] = "z";
  CHECK(key_of(j) == "axis");
  j = good;
  j["domain"] = "frequency";
  CHECK(key_of(j) == "domain");
  j = good;
  j["convention"] = "UX = x - floor(x), 1-based";
  CHECK(key_of(j) == "convention");
  j = good;
  j["format"] = "something.else";
  CHECK(key_of(j) == "format");
  j = good;
  j["version"] = 2;
  CHECK(key_of(j) == "version");
  j = good;
  j["stats"].erase("points");
  CHECK(key_of(j) == "points");
  CHECK(key_of(json::array()) == "model");
  // An integrated model whose inner step model is broken names the inner field.
  IntegrationParams ip;
  json ji = to_json(*integrate_step_model(fit_step_model(cal[0], poly), ip));
  ji["step_model"]["method"] = "nope";
  CHECK(key_of(ji) == "method");
  ji = to_json(*integrate_step_model(fit_step_model(cal[0], poly), ip));
  ji["form"] = "cubic";
  CHECK(key_of(ji) == "form");
  // A step-domain model is not a correction for centroids.
  CHECK_THROWS_AS(correction_set_from_json(good), ParamError);
  // Files that are not JSON.
  const std::string path = std::string(STARSIM_BINARY_DIR) + "/test_compensation_bad.json";
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fputs("{ \"format\": ", f);
    std::fclose(f);
  }
  CHECK_THROWS_AS(load_json_file(path), starsim::InputError);
  std::remove(path.c_str());
  CHECK_THROWS_AS(load_json_file(path), starsim::InputError);
}

// Fuzz regressions (tests/fuzz/regressions/fuzz_json): these inputs once
// overflowed the stack or took seconds to load.
TEST_CASE("JSON nested deeper than 64 levels is refused before it is parsed", "[compensation][json]") {
  const std::string deep = "{\"centroider\": " + std::string(20000, '[') + std::string(20000, ']') + "}";
  CHECK_THROWS_WITH(parse_json_text(deep, "m.json"), Catch::Matchers::Contains("m.json") &&
                                                         Catch::Matchers::Contains("nested deeper than 64"));
  // Brackets inside strings do not count; 64 levels are fine.
  CHECK_NOTHROW(parse_json_text("{\"a\": \"[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[\"}", "m.json"));
  CHECK_NOTHROW(parse_json_text(std::string(64, '[') + std::string(64, ']'), "m.json"));
  // A number beyond double is malformed input too (nlohmann throws out_of_range).
  CHECK_THROWS_AS(parse_json_text("{\"big\": 1e400}", "m.json"), starsim::InputError);
}

TEST_CASE("An integrated model's table_size above 65536 is refused", "[compensation][json]") {
  IntegrationParams p;
  p.table_size = 1 << 16;
  CHECK_NOTHROW(p.validate());
  p.table_size = (1 << 16) + 1;
  CHECK_THROWS_AS(p.validate(), ParamError);
}
