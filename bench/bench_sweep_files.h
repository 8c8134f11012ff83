#pragma once
// The benchmark sweep of issue 7, shared by bench_sweep and bench_shard:
// DIR/base.toml is the paper scenario reduced to its run centre_x (95
// positions x 15 frames of 32 x 32; the y reference and the Table 1 rows that
// name other runs, and their reference figures, removed), DIR/sweep.toml sweeps its read noise over
// `points` values from 10 to 60 e-. The base names its sensor (builtin:hu2017);
// DIR/base_inline.toml is the same scenario with the sensor's sections written
// out (no `sensor` key), swept by DIR/sweep_inline.toml: the sensor's cost.
#include <filesystem>
#include <fstream>
#include <string>

#include "starsim/experiments/microstep_scenario.h"
#include "starsim/scene/overrides.h"
#include "starsim/scene/param_table.h"
#include "starsim/scene/scenario.h"

namespace starsim::bench {

inline void write_bench_sweep(const std::filesystem::path& dir, int points, double lo = 10.0, double hi = 60.0) {
  toml::table doc = scene::parse_toml(experiments::default_microstep_scenario_text(), "hu2017");
  toml::array* runs = doc["microstep"]["run"].as_array();
  toml::array kept;
  for (auto& r : *runs)
    if (r.as_table()->get("name")->value<std::string>() == std::string("centre_x")) kept.push_back(*r.as_table());
  *runs = kept;
  doc["compensation"].as_table()->erase("reference_y");
  doc["report"].as_table()->erase("table1_edge");
  doc["report"].as_table()->erase("table1_diagonal");
  if (toml::table* ref = doc["report"]["reference"].as_table()) {  // the seed's rows of the runs left out
    ref->erase("edge");
    ref->erase("diagonal");
  }
  std::ofstream(dir / "base.toml") << scene::to_toml_text(doc);
  toml::table inline_doc = scene::make_document(scene::to_toml_text(doc), "base", {}).root;
  inline_doc.erase("sensor");
  std::ofstream(dir / "base_inline.toml") << scene::to_toml_text(inline_doc);
  for (const char* name : {"", "_inline"}) {
    std::ofstream f(dir / ("sweep" + std::string(name) + ".toml"));
    f << "[sweep]\ntitle = \"bench\"\nbase = \"base" << name << ".toml\"\n"
      << "[[sweep.axis]]\nkey = \"detector.read_noise_e\"\nlinspace = [" << lo << ", " << hi << ", " << points
      << "]\n";
  }
}

}  // namespace starsim::bench
