// starsim regress (commands.h): every study and its baseline is loaded (bad
// input: exit 2, nothing run or written) before any runs; then each runs and
// compares.
#include <algorithm>
#include <filesystem>

#include "commands.h"
#include "starsim/core/error.h"
#include "starsim/core/run_inputs.h"
#include "starsim/io/output_dir.h"

#ifndef STARSIM_VERSION
#define STARSIM_VERSION "unknown"
#endif

namespace starsim::cli {

namespace fs = std::filesystem;
using namespace starsim::study;

std::vector<scene::Override> OverrideArgs::parsed() const {
  std::vector<scene::Override> o;
  for (const auto& k : unsets) o.push_back(scene::parse_unset(k));
  for (const auto& a : sets) o.push_back(scene::parse_override(a));
  return o;
}
std::vector<std::string> OverrideArgs::origins() const {
  std::vector<std::string> o;
  for (const auto& k : unsets) o.push_back("--unset " + k);
  for (const auto& a : sets) o.push_back("--set " + a);
  return o;
}
std::vector<std::string> OverrideArgs::args() const {
  std::vector<std::string> o;
  for (const auto& k : unsets) o.insert(o.end(), {"--unset", k});
  for (const auto& a : sets) o.insert(o.end(), {"--set", a});
  return o;
}

std::vector<std::string> suite_files(std::vector<std::string> files) {
  if (!files.empty()) return files;
  const fs::path dir = "scenarios/regress";
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw InputError("regress: no study given and ./scenarios/regress not found (give STUDY.toml files, or "
                     "run from the starsim source folder)");
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (e.is_regular_file() && n.size() > 5 && n.ends_with(".toml") && !n.ends_with(".baseline.toml"))
      files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError("regress: scenarios/regress has no study files");
  return files;
}

Suite load_suite(const std::vector<std::string>& files, const std::vector<scene::Override>& overrides,
                 BaselineUse use, const Shard* shard) {
  Suite s;
  std::size_t offset = 0;  // global number of the study's first task (shard.h)
  for (auto f : files) {
    if (f.ends_with(".baseline.toml")) {  // the baseline names its study
      const Baseline b = load_baseline(f);
      f = (fs::path(f).parent_path() / b.study).lexically_normal().string();
    }
    s.specs.push_back(load_regress(f, overrides));
    const auto& spec = s.specs.back();
    if (shard && spec.fieldgrid)
      throw InputError(spec.file + ": a field-grid study runs whole, not as shards: run it with `starsim regress " +
                       spec.file + "`");
    s.plans.push_back(shard ? plan_regress(spec, shard_points(*shard, offset, spec.sweep.replicates))
                            : plan_regress(spec));
    offset += s.plans.back().tasks.size();
    std::error_code ec;
    if (use == BaselineUse::None || (use == BaselineUse::Update && !fs::exists(s.specs.back().baseline_file, ec)))
      s.baselines.emplace_back();
    else
      s.baselines.push_back(load_baseline(s.specs.back().baseline_file));
    if (use == BaselineUse::Compare) check_baseline(s.specs.back(), *s.baselines.back());
  }
  return s;
}

int finish_suite(const Suite& suite, const std::function<Baseline(std::size_t)>& now_of, bool update,
                 const std::string& junit, Console& console) {
  if (!junit.empty()) refuse_input_as_output(junit, "--junit");  // every study, baseline and base is loaded
  std::vector<RegressReport> reports;
  bool failed = false;
  for (std::size_t i = 0; i < suite.specs.size(); ++i) {
    const auto& spec = suite.specs[i];
    const auto& old = suite.baselines[i];
    const Baseline now = now_of(i);
    console.finish();
    if (update) {
      const std::string diff = old ? baseline_diff(*old, now) : "";
      io::write_text_atomic(spec.baseline_file, baseline_toml(now));
      if (!old) console.out("new baseline " + spec.baseline_file + ": " + std::to_string(now.rows.size()) + " numbers\n");
      else if (diff.empty() && old->study_hash != now.study_hash)
        console.out("updated " + spec.baseline_file + ": the study's hash (" + old->study_hash + " -> " +
                    now.study_hash + "); no number changed\n");
      else if (diff.empty()) console.out("unchanged " + spec.baseline_file + "\n");
      else console.out("updated " + spec.baseline_file + ": " + diff);
      continue;
    }
    reports.push_back(compare_baseline(spec, *old, now));
    failed = failed || !reports.back().passed();
    std::string text = regress_text(reports.back());
    if (console.verbose) text += detectable_text(reports.back());
    console.out(text);
  }
  if (update) return 0;
  if (!junit.empty()) io::write_text_atomic(junit, junit_xml(reports));
  std::size_t passed = 0;
  for (const auto& r : reports) passed += r.passed();
  console.out(std::to_string(passed) + " of " + std::to_string(reports.size()) + " studies pass" +
              (failed ? ": regression (exit 3)\n" : "\n"));
  return failed ? 3 : 0;
}

int run_regress(const std::vector<std::string>& files, const OverrideArgs& ov, bool update, const std::string& junit,
                Console& console) {
  if (update && !ov.empty())
    throw InputError(
        "regress --update: --set/--unset would make a baseline the study file does not describe; put the overrides "
        "in the study's [regress] set");
  const Suite suite = load_suite(suite_files(files), ov.parsed(), update ? BaselineUse::Update : BaselineUse::Compare);
  return finish_suite(
      suite,
      [&](std::size_t i) {
        return run_study(suite.specs[i], suite.plans[i], STARSIM_VERSION,
                         console.monitor("regress " + suite.specs[i].name));
      },
      update, junit, console);
}

}  // namespace starsim::cli
