// Shards and merge (shard.h).
#include "starsim/study/shard.h"

#include <atomic>
#include <filesystem>
#include <map>
#include <optional>

#include "starsim/core/error.h"
#include "starsim/core/experiment.h"
#include "starsim/core/limits.h"
#include "starsim/io/output_dir.h"

namespace starsim::study {

namespace fs = std::filesystem;

namespace {

constexpr const char* kShardFile = "shard.json";

std::string read_json_text(const fs::path& p) { return read_text_file(p, kMaxJsonBytes, "shard"); }

// The tasks one shard owns, as an experiment (core/experiment.h) over the
// studies' plans: task j is study s, plan task t.
class ShardExperiment {
 public:
  using TaskResult = study::TaskResult;
  using Results = std::vector<TaskResult>;
  struct Ref {
    std::size_t study, task;
  };
  ShardExperiment(const std::vector<const SweepPlan*>& plans, std::vector<Ref> refs, Monitor monitor)
      : plans_(plans), refs_(std::move(refs)), monitor_(std::move(monitor)) {}
  std::vector<std::string> plan() const {
    std::vector<std::string> ids;
    for (const auto& r : refs_) ids.push_back(plans_[r.study]->tasks[r.task].id);
    return ids;
  }
  TaskResult run(std::size_t j) const {
    const Ref& r = refs_[j];
    return run_task(*plans_[r.study], plans_[r.study]->tasks[r.task], monitor_);
  }
  Results reduce(std::vector<TaskResult> tasks) const { return tasks; }
  const Ref& ref(std::size_t j) const { return refs_[j]; }

 private:
  const std::vector<const SweepPlan*>& plans_;
  std::vector<Ref> refs_;
  Monitor monitor_;
};
static_assert(Experiment<ShardExperiment>);

fs::path point_file(const fs::path& dir, const ShardJob& job, std::size_t study, const std::string& id) {
  return dir / "points" / job.names[study] / (id + ".json");
}

std::optional<TaskResult> read_point(const fs::path& f) {
  std::error_code ec;
  if (!fs::is_regular_file(f, ec)) return std::nullopt;
  try {
    return task_from_json(nlohmann::json::parse(read_json_text(f)), f.string());
  } catch (const std::exception&) {
    return std::nullopt;  // a damaged file: the task runs again
  }
}

struct ShardHeader {
  ShardJob job;
  Shard shard;
};

ShardHeader read_header(const fs::path& dir) {
  const fs::path f = dir / kShardFile;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_json_text(f));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(f.string() + ": not a shard file (" + e.what() + ")");
  }
  ShardHeader h;
  h.job = ShardJob::from_json(j, f.string());
  try {
    h.shard.index = j.at("shard").get<std::size_t>();
    h.shard.count = h.job.shards;
  } catch (const nlohmann::json::exception&) {
    throw InputError(f.string() + ": key 'shard': missing or not an integer");
  }
  if (h.shard.index < 1 || h.shard.index > h.shard.count)
    throw InputError(f.string() + ": key 'shard': " + std::to_string(h.shard.index) + " is not in 1.." +
                     std::to_string(h.shard.count));
  return h;
}

nlohmann::json header_json(const ShardJob& job, const Shard& shard) {
  nlohmann::json j = job.to_json();
  j["shard"] = shard.index;
  return j;
}

// The first field in which two jobs differ, for messages.
std::string first_difference(const ShardJob& a, const ShardJob& b) {
  if (a.command != b.command) return "command (" + a.command + " / " + b.command + ")";
  if (a.version != b.version) return "starsim version (" + a.version + " / " + b.version + ")";
  if (a.cwd != b.cwd) return "working directory (" + a.cwd + " / " + b.cwd + ")";
  if (a.files != b.files) return "study files";
  if (a.overrides != b.overrides) return "--set/--unset overrides";
  if (a.fingerprints != b.fingerprints) return "study contents (a sweep file or base scenario changed)";
  if (a.shards != b.shards) return "shard count (" + std::to_string(a.shards) + " / " + std::to_string(b.shards) + ")";
  return "tasks";
}

}  // namespace

Shard parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  auto number = [&](const std::string& s) -> std::optional<std::size_t> {
    if (s.empty() || s.size() > 7 || s.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
    return std::size_t(std::stoul(s));
  };
  const auto k = slash == std::string::npos ? std::nullopt : number(text.substr(0, slash));
  const auto n = slash == std::string::npos ? std::nullopt : number(text.substr(slash + 1));
  if (!k || !n) throw InputError("--shard '" + text + "': give K/N, shard K of N (e.g. --shard 2/8)");
  if (*n < 1 || *n > 1000000) throw InputError("--shard '" + text + "': N must be in 1..1000000");
  if (*k < 1 || *k > *n)
    throw InputError("--shard '" + text + "': K must be in 1.." + std::to_string(*n) + " (shards count from 1)");
  return {*k, *n};
}

std::function<bool(std::size_t)> shard_points(const Shard& shard, std::size_t offset, int replicates) {
  return [shard, offset, replicates](std::size_t p) {
    for (int r = 0; r < replicates; ++r)
      if (shard.owns(offset + p * std::size_t(replicates) + std::size_t(r))) return true;
    return false;
  };
}

std::size_t ShardJob::total_tasks() const {
  std::size_t n = 0;
  for (auto t : tasks) n += t;
  return n;
}

nlohmann::json ShardJob::to_json() const {
  return {{"starsim_shard", 1},   {"command", command}, {"version", version},
          {"cwd", cwd},           {"files", files},     {"overrides", overrides},
          {"names", names},       {"fingerprints", fingerprints},
          {"tasks", tasks},       {"shards", shards}};
}

ShardJob ShardJob::from_json(const nlohmann::json& j, const std::string& what) {
  ShardJob job;
  try {
    if (j.at("starsim_shard").get<int>() != 1) throw InputError(what + ": key 'starsim_shard': unknown format");
    job.command = j.at("command").get<std::string>();
    job.version = j.at("version").get<std::string>();
    job.cwd = j.at("cwd").get<std::string>();
    job.files = j.at("files").get<std::vector<std::string>>();
    job.overrides = j.at("overrides").get<std::vector<std::string>>();
    job.names = j.at("names").get<std::vector<std::string>>();
    job.fingerprints = j.at("fingerprints").get<std::vector<std::string>>();
    job.tasks = j.at("tasks").get<std::vector<std::size_t>>();
    job.shards = j.at("shards").get<std::size_t>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(what + ": not a starsim shard file (" + e.what() + ")");
  }
  const std::size_t n = job.files.size();
  if (n == 0 || job.names.size() != n || job.fingerprints.size() != n || job.tasks.size() != n || job.shards < 1)
    throw InputError(what + ": inconsistent shard file (files, names, fingerprints and tasks differ in length)");
  for (const auto& name : job.names)
    if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..")
      throw InputError(what + ": key 'names': '" + name + "' is not a folder name");
  return job;
}

ShardOutcome run_shard(const ShardJob& job, const std::vector<const SweepPlan*>& plans, const Shard& shard,
                       const std::string& dir_text, const ShardOptions& options) {
  const Monitor& monitor = options.monitor;
  const fs::path dir(dir_text);
  std::error_code ec;
  if (fs::is_symlink(dir, ec)) throw InputError(dir.string() + ": is a symbolic link; give the folder itself");
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) throw InputError(dir.string() + ": exists and is not a folder");
  if (fs::exists(dir / kShardFile, ec)) {
    std::optional<ShardHeader> h;
    std::string why;
    try {
      h = read_header(dir);
    } catch (const InputError& e) {
      why = e.what();
    }
    if (h && h->job == job && h->shard.index == shard.index) {
      if (!options.resume && !options.force)
        throw InputError(dir.string() + ": holds shard " + shard.text() + " of this job already: add --resume to "
                         "finish it, or --force to start it over");
      if (options.force) fs::remove_all(dir, ec);
    } else if (!options.force) {
      throw InputError(dir.string() + ": holds " +
                       (h ? "shard " + h->shard.text() + " of a job that differs in its " +
                                (h->job == job ? std::string("shard index") : first_difference(h->job, job))
                          : "a damaged shard file (" + why + ")") +
                       ": give another --out, or --force to discard it");
    } else {
      fs::remove_all(dir, ec);
    }
  } else if (fs::exists(dir, ec) && !fs::is_empty(dir, ec) && !options.force) {
    throw InputError(dir.string() + ": exists, is not empty and is not a shard folder (add --force to replace it)");
  } else if (fs::exists(dir, ec) && options.force) {
    fs::remove_all(dir, ec);
  }
  for (const auto& name : job.names) {
    fs::create_directories(dir / "points" / name, ec);
    if (ec) throw OutputError((dir / "points" / name).string() + ": cannot create the folder: " + ec.message());
  }
  io::write_text_atomic(dir / kShardFile, header_json(job, shard).dump(1) + "\n");

  // The tasks this shard owns; those already committed are read back.
  std::vector<ShardExperiment::Ref> refs;
  std::size_t g = 0;
  for (std::size_t s = 0; s < plans.size(); ++s)
    for (std::size_t t = 0; t < plans[s]->tasks.size(); ++t, ++g)
      if (shard.owns(g)) refs.push_back({s, t});
  ShardOutcome outcome;
  outcome.owned = refs.size();
  std::vector<std::optional<TaskResult>> known(refs.size());
  for (std::size_t j = 0; j < refs.size(); ++j) {
    known[j] = read_point(point_file(dir, job, refs[j].study, plans[refs[j].study]->tasks[refs[j].task].id));
    outcome.resumed += known[j].has_value();
  }
  if (outcome.resumed) monitor.note("resumed " + std::to_string(outcome.resumed) + " committed tasks");

  std::atomic<std::uint64_t> done{outcome.resumed};
  Monitor task_monitor = warnings_once(monitor);  // positions as a heartbeat of "tasks"
  task_monitor.on_progress = [&](std::string_view, std::uint64_t, std::uint64_t) {
    monitor.progress("tasks", done.load(), refs.size());
  };
  const ShardExperiment experiment(plans, refs, task_monitor);
  monitor.progress("tasks", done.load(), refs.size());
  const CommitFn<ShardExperiment> commit = [&](std::size_t j, TaskResult& r) {
    const auto& ref = experiment.ref(j);
    io::write_text_atomic(point_file(dir, job, ref.study, plans[ref.study]->tasks[ref.task].id),
                          to_json(r).dump() + "\n");
    monitor.progress("tasks", done.fetch_add(1) + 1, refs.size());
  };
  keeping_finished_tasks([&] { return run_tasks(experiment, std::move(known), commit); },
                         [&] {
                           return std::to_string(done.load()) + " of " + std::to_string(refs.size()) +
                                  " tasks of the shard are kept in " + dir.string() +
                                  " (the same command with --resume finishes it)";
                         });
  outcome.run = outcome.owned - outcome.resumed;
  outcome.summary = "shard " + shard.text() + ": " + std::to_string(outcome.owned) + " of " +
                    std::to_string(job.total_tasks()) + " tasks committed in " + dir.string() + " (" +
                    std::to_string(outcome.run) + " run, " + std::to_string(outcome.resumed) + " resumed)\n";
  return outcome;
}

ShardJob read_shard_job(const std::string& dir) { return read_header(dir).job; }

ShardSet open_shards(const std::vector<std::string>& dirs, const std::string& version) {
  if (dirs.empty()) throw InputError("merge: give the shard folders (or the folder holding them)");
  // Expand: a folder without shard.json stands for the shard folders in it.
  std::vector<fs::path> folders;
  for (const auto& d : dirs) {
    const fs::path p(d);
    std::error_code ec;
    if (!fs::is_directory(p, ec)) throw InputError(d + ": no such folder");
    if (fs::exists(p / kShardFile, ec)) {
      folders.push_back(p);
      continue;
    }
    std::vector<fs::path> inside;
    for (const auto& e : fs::directory_iterator(p, ec))
      if (e.is_directory(ec) && fs::exists(e.path() / kShardFile, ec)) inside.push_back(e.path());
    if (inside.empty())
      throw InputError(d + ": neither a shard folder (no shard.json) nor a folder holding shard folders");
    std::sort(inside.begin(), inside.end());
    folders.insert(folders.end(), inside.begin(), inside.end());
  }
  ShardSet set;
  std::map<std::size_t, fs::path> by_index;
  fs::path first;
  for (const auto& f : folders) {
    const ShardHeader h = read_header(f);
    if (first.empty()) {
      set.job = h.job;
      first = f;
      if (h.job.version != version)
        throw InputError(f.string() + ": made by starsim " + h.job.version + ", this is starsim " + version +
                         ": merge with the binary that ran the shards, or rerun them");
    } else if (!(h.job == set.job)) {
      throw InputError(f.string() + ": belongs to another job than " + first.string() + ": they differ in the " +
                       first_difference(set.job, h.job));
    }
    const auto [it, fresh] = by_index.emplace(h.shard.index, f);
    if (!fresh) {
      std::error_code ec;
      const bool same = fs::equivalent(it->second, f, ec);  // device and inode
      throw InputError(f.string() + ": shard " + h.shard.text() + " given twice" +
                       (same ? " (the same folder)" : " (also " + it->second.string() + ")"));
    }
  }
  std::vector<std::string> absent;
  for (std::size_t k = 1; k <= set.job.shards; ++k) {
    const auto it = by_index.find(k);
    if (it == by_index.end()) absent.push_back(std::to_string(k));
    set.dirs.push_back(it == by_index.end() ? std::string() : it->second.string());
  }
  if (!absent.empty()) {
    std::string list;
    for (std::size_t i = 0; i < absent.size() && i < 8; ++i) list += (i ? ", " : "") + absent[i];
    if (absent.size() > 8) list += ", ... (" + std::to_string(absent.size()) + " in all)";
    throw InputError("merge: shard" + std::string(absent.size() > 1 ? "s " : " ") + list + " of " +
                     std::to_string(set.job.shards) + (absent.size() > 1 ? " are" : " is") +
                     " missing from the folders given (the first: " + first.string() +
                     "): run " + (absent.size() > 1 ? "them" : "it") + ", or give " +
                     (absent.size() > 1 ? "their folders" : "its folder"));
  }
  return set;
}

std::vector<std::vector<TaskResult>> collect_shards(const ShardSet& set, const std::vector<const SweepPlan*>& plans) {
  const ShardJob& job = set.job;
  if (plans.size() != job.files.size()) throw InputError("merge: the job has " + std::to_string(job.files.size()) +
                                                         " studies, " + std::to_string(plans.size()) + " loaded");
  std::vector<std::vector<TaskResult>> out(plans.size());
  std::vector<std::size_t> missing(job.shards, 0), owned(job.shards, 0);
  std::vector<std::string> first_missing(job.shards);
  std::size_t g = 0;
  for (std::size_t s = 0; s < plans.size(); ++s) {
    if (plans[s]->tasks.size() != job.tasks[s])
      throw InputError(job.files[s] + ": has " + std::to_string(plans[s]->tasks.size()) + " tasks now, the shards " +
                       std::to_string(job.tasks[s]) + ": it changed since they ran");
    for (std::size_t t = 0; t < plans[s]->tasks.size(); ++t, ++g) {
      const std::size_t k = g % job.shards;
      ++owned[k];
      auto r = read_point(point_file(set.dirs[k], job, s, plans[s]->tasks[t].id));
      if (!r) {
        if (!missing[k]++) first_missing[k] = plans[s]->tasks[t].id;
        continue;
      }
      out[s].push_back(std::move(*r));
    }
  }
  std::string why;
  std::size_t incomplete = 0;
  for (std::size_t k = 0; k < job.shards; ++k) {
    if (!missing[k]) continue;
    if (incomplete++ < 4)
      why += std::string(why.empty() ? "" : "; ") + "shard " + std::to_string(k + 1) + " (" + set.dirs[k] +
             ") lacks " + std::to_string(missing[k]) + " of its " + std::to_string(owned[k]) + " tasks (e.g. " +
             first_missing[k] + ")";
  }
  if (incomplete)
    throw InputError("merge: " + std::to_string(incomplete) + " of " + std::to_string(job.shards) +
                     " shards incomplete: " + why + (incomplete > 4 ? "; ..." : "") +
                     ": finish them with --resume (a requeued array task does), then merge");
  return out;
}

}  // namespace starsim::study
