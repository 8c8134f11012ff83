#pragma once
// Scale-out: a study's tasks split into N shards that run anywhere (other
// processes, machines, Slurm array tasks), and a merge that reduces them into
// exactly the result a local run gives.
//
// Assignment: the tasks of every study of a job, concatenated in study then
// plan order, are numbered g = 0, 1, ...; shard K of N (1-based) owns the
// tasks with g mod N == K - 1. Round robin spreads expensive points (a long
// axis value) over all shards; it depends only on the plan, which the
// fingerprint pins, so it is stable under resume.
//
// A shard folder (--shard K/N --out DIR) holds
//   shard.json           the job: command, starsim version and build, working
//                        directory, files and overrides as given, per-study
//                        fingerprint and task count, K and N
//   points/S/ID.json     one committed task of study S (written atomically the
//                        moment it finishes: the same text a local sweep's
//                        checkpoint holds)
// A killed shard (SIGKILL, node failure) keeps its committed tasks; SIGTERM
// (scancel, preemption) exits 143 with them in place; the same command with
// --resume runs only the rest. Nothing is locked (locks are unreliable on
// network filesystems): two copies of one shard write the same bytes.
//
// Merge: shard folders (or folders holding them) are checked to be one job
// (same command, version and build, files, overrides, fingerprints, N; each
// index once) and complete (every task committed); anything else is an
// InputError naming the folder and what differs or is missing. The studies
// are then loaded again in the job's working directory, their fingerprints
// compared with the recorded ones, and the tasks handed back in plan order.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "starsim/core/monitor.h"
#include "starsim/study/sweep.h"
#include "starsim/study/sweep_run.h"

namespace starsim::study {

struct Shard {
  std::size_t index = 1, count = 1;  // K of N, 1 <= K <= N
  std::string text() const { return std::to_string(index) + "/" + std::to_string(count); }
  bool owns(std::size_t task) const { return task % count == index - 1; }
};
// "K/N" (1 <= K <= N <= 1000000); InputError "--shard 'X': reason".
Shard parse_shard(const std::string& text);
// The points of a study whose tasks start at global number `offset` that
// `shard` needs (it owns one of their `replicates` tasks): a plan_sweep filter.
std::function<bool(std::size_t point)> shard_points(const Shard& shard, std::size_t offset, int replicates);

// The job a shard belongs to (shard.json without K).
struct ShardJob {
  std::string command;                     // "sweep" or "regress"
  std::string version;                     // starsim version and build ("0.1.0 build 1a2b...")
  std::string cwd;                         // absolute: the files below are read relative to it
  std::vector<std::string> files;          // sweep / study files as given on the command line
  std::vector<std::string> overrides;      // command-line --unset/--set as given ("--set k=v")
  std::vector<std::string> names;          // folder of each study under points/
  std::vector<std::string> fingerprints;   // one per study: what its tasks depend on
  std::vector<std::size_t> tasks;          // task count per study
  std::size_t shards = 1;                  // N
  std::size_t total_tasks() const;
  nlohmann::json to_json() const;
  static ShardJob from_json(const nlohmann::json& j, const std::string& what);
  bool operator==(const ShardJob&) const = default;
};

struct ShardOptions {
  bool force = false;   // discard a folder holding another job's (or another shard's) tasks
  bool resume = false;  // finish this shard from its committed tasks
  Monitor monitor;      // progress in tasks, warnings, notes
};
struct ShardOutcome {
  std::size_t owned = 0, run = 0, resumed = 0;
  std::string summary;  // one line
};
// Runs shard `shard` of `job` (plans: one per study, in job order) into `dir`.
ShardOutcome run_shard(const ShardJob& job, const std::vector<const SweepPlan*>& plans, const Shard& shard,
                       const std::string& dir, const ShardOptions& options = {});

// The job recorded in DIR/shard.json (InputError when damaged).
ShardJob read_shard_job(const std::string& dir);

// The shard folders of `dirs` (a folder without shard.json stands for the
// shard folders directly inside it), checked to be one job made by `version`.
struct ShardSet {
  ShardJob job;
  std::vector<std::string> dirs;  // by shard index - 1
};
ShardSet open_shards(const std::vector<std::string>& dirs, const std::string& version);

// Every task of every study (plans loaded again in job.cwd, job order), in
// plan order, read from the shard that owns it. InputError when a study's
// fingerprint or task count differs from the job's, or tasks are missing
// (naming each incomplete shard, its folder and the command that finishes it).
std::vector<std::vector<TaskResult>> collect_shards(const ShardSet& set, const std::vector<const SweepPlan*>& plans);

}  // namespace starsim::study
