// libFuzzer target: the compensation-model JSON readers,
// starsim::analysis::model_from_json and correction_set_from_json
// (analysis/compensation_json.h), behind nlohmann::json::parse.
//
// Expected failures: nlohmann::json::exception (malformed JSON, and the
// library's typed access), starsim::ParamError (validation) and
// starsim::InputError. Anything else, a crash, a sanitizer report or a hang
// is a finding.
//
// A model or set the reader accepts must be usable and must round-trip:
// evaluate()/correct()/compensate() at a few points, then
// to_json -> dump -> parse -> *_from_json gives bit-identical values
// ("Doubles are written with round-trip precision").
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "fuzz_common.h"
#include "starsim/analysis/compensation.h"
#include "starsim/analysis/compensation_json.h"
#include "starsim/core/error.h"

namespace {

using nlohmann::json;
namespace an = starsim::analysis;

const double kU[] = {0.0, 0.125, 0.25, 0.5, 0.75, 0.999, 1.0, -0.3, 7.6, -1e-17, 123456.789};

bool same(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || std::memcmp(&a, &b, sizeof a) == 0;
}

std::vector<double> values(const an::CompensationModel& m) {
  std::vector<double> out;
  for (double u : kU)
    for (double v : {0.0, 0.3, 0.9}) out.push_back(m.evaluate(u, v));
  return out;
}

void exercise(const an::CompensationModel& m) {
  (void)m.method();
  (void)m.parameters_json();
  (void)values(m);
  const std::vector<an::Point2> pts{{0.0, 0.0}, {10.25, 3.75}, {-2.5, 511.999}};
  try {
    (void)an::correct(m, 12.3, 4.5);
    (void)an::compensate(m, pts);
  } catch (const starsim::ParamError&) {  // step-domain model: documented
    if (m.domain() == an::Domain::Position) throw;
  }
}

void check_same_values(const an::CompensationModel& a, const an::CompensationModel& b, const std::string& dump) {
  if (a.method() != b.method() || a.axis() != b.axis() || a.domain() != b.domain())
    starsim_fuzz::property_failed("round trip changed the model kind", dump);
  const auto va = values(a), vb = values(b);
  for (std::size_t i = 0; i < va.size(); ++i)
    if (!same(va[i], vb[i]))
      starsim_fuzz::property_failed("round trip changed evaluate()",
                                    std::to_string(va[i]) + " -> " + std::to_string(vb[i]) + "\n" + dump);
}

// A single model: model_from_json, and what correction_set_from_json makes of it.
void fuzz_model(const json& j) {
  an::LoadedModel m;
  try {
    m = an::model_from_json(j);
  } catch (const starsim::ParamError& e) {
    return starsim_fuzz::note(e.what());
  } catch (const starsim::InputError& e) {
    return starsim_fuzz::note(e.what());
  } catch (const json::exception& e) {
    return starsim_fuzz::note(e.what());
  }
  starsim_fuzz::note("model accepted");
  if (!m.model) starsim_fuzz::property_failed("model_from_json returned no model", j.dump());
  exercise(*m.model);
  const std::string dump = an::to_json(*m.model, m.provenance).dump();
  const an::LoadedModel again = an::model_from_json(json::parse(dump));  // must not throw
  check_same_values(*m.model, *again.model, dump);
  // As a correction set (a position-domain model corrects its own axis); the
  // model is built a third time, so skip the costliest integrated tables.
  const auto ts = j.find("table_size");
  if (ts != j.end() && ts->is_number() && ts->get<double>() > 65536) return;
  try {
    const an::LoadedSet set = an::correction_set_from_json(j);
    const an::ModelPtr& own = m.model->axis() == an::Axis::X ? set.set.x : set.set.y;
    const an::ModelPtr& other = m.model->axis() == an::Axis::X ? set.set.y : set.set.x;
    if (!own || other) starsim_fuzz::property_failed("a single model does not correct its own axis only", dump);
    check_same_values(*m.model, *own, dump);
    (void)an::compensate(set.set, std::vector<an::Point2>{{3.5, 4.25}, {-1e6, 1e6}});
  } catch (const starsim::ParamError&) {  // step-domain model: documented
    if (m.model->domain() == an::Domain::Position) throw;
  }
}

// A correction set file (or a single model read as one).
void fuzz_set(const json& j) {
  an::LoadedSet s;
  try {
    s = an::correction_set_from_json(j);
  } catch (const starsim::ParamError& e) {
    return starsim_fuzz::note(e.what());
  } catch (const starsim::InputError& e) {
    return starsim_fuzz::note(e.what());
  } catch (const json::exception& e) {
    return starsim_fuzz::note(e.what());
  }
  starsim_fuzz::note("set accepted");
  s.set.validate();  // must not throw: the reader validated it
  if (s.set.x) exercise(*s.set.x);
  if (s.set.y) exercise(*s.set.y);
  const std::vector<an::Point2> pts{{0.0, 0.0}, {10.25, 3.75}, {-2.5, 511.999}, {1e9, -1e9}};
  const auto out = an::compensate(s.set, pts);
  if (out.size() != pts.size()) starsim_fuzz::property_failed("compensate changed the count", j.dump());
  const std::string dump = an::to_json(s.set, s.provenance).dump();
  const an::LoadedSet again = an::correction_set_from_json(json::parse(dump));  // must not throw
  if (bool(s.set.x) != bool(again.set.x) || bool(s.set.y) != bool(again.set.y))
    starsim_fuzz::property_failed("round trip changed which axes are corrected", dump);
  if (s.set.x) check_same_values(*s.set.x, *again.set.x, dump);
  if (s.set.y) check_same_values(*s.set.y, *again.set.y, dump);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  json j;
  try {
    // The readers' own entry point: depth-checked before nlohmann parses it.
    j = an::parse_json_text(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.json");
  } catch (const starsim::InputError& e) {
    starsim_fuzz::note(e.what());
    return 0;
  }
  // Each file goes down one path (a model file through model_from_json, all
  // others through correction_set_from_json), so a costly model (an
  // integrated table of 2^16 cells) is built twice per input, not four times.
  const bool model_file = j.is_object() && j.contains("format") && j["format"] == "starsim.compensation_model";
  if (model_file) {
    fuzz_model(j);
  } else {
    fuzz_set(j);
    try {  // a set file, or garbage: model_from_json must refuse it cleanly
      (void)an::model_from_json(j);
    } catch (const starsim::ParamError&) {
    } catch (const starsim::InputError&) {
    } catch (const json::exception&) {
    }
  }
  return 0;
}
