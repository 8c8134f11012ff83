// Shards, merge and Slurm scripts (study/shard.h, study/slurm.h).
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "experiments_test_util.h"
#include "starsim/core/error.h"
#include "starsim/study/shard.h"
#include "starsim/study/slurm.h"
#include "starsim/study/sweep_run.h"

using namespace starsim;
using namespace starsim::study;
namespace fs = std::filesystem;

namespace {

std::string tmp_dir() {
  static const std::string dir = [] {
    const fs::path d = experiments::test::scratch_root("shard");
    fs::remove_all(d);
    fs::create_directories(d);
    std::ofstream(d / "base.toml") << experiments::test::small_scenario(
        "positions = 12\nframes_per_position = 2\n", "", "\n[compensation]\norder = 3\nmethods = [\"polynomial\"]\n");
    return d.string();
  }();
  return dir;
}

SweepPlan small_plan() {
  return plan_sweep(parse_sweep("[sweep]\nbase = \"base.toml\"\nreplicates = 2\n[[sweep.axis]]\n"
                                "key = \"detector.fill_x\"\nvalues = [0.6, 0.8, 1.0]\n",
                                "sw.toml", tmp_dir()));
}

ShardJob job_of(const SweepPlan& plan, std::size_t shards) {
  ShardJob j;
  j.command = "sweep";
  j.version = "test";
  j.cwd = tmp_dir();
  j.files = {"sw.toml"};
  j.names = {"sw"};
  j.fingerprints = {sweep_fingerprint(plan.spec)};
  j.tasks = {plan.tasks.size()};
  j.shards = shards;
  return j;
}

}  // namespace

TEST_CASE("shards partition the tasks: each task in exactly one shard, sizes within one of each other", "[shard]") {
  for (std::size_t n : {1, 2, 3, 7, 64}) {
    std::vector<std::size_t> size(n, 0);
    for (std::size_t t = 0; t < 1000; ++t) {
      int owners = 0;
      for (std::size_t k = 1; k <= n; ++k)
        if (Shard{k, n}.owns(t)) {
          ++owners;
          ++size[k - 1];
        }
      CHECK(owners == 1);
    }
    const auto [lo, hi] = std::minmax_element(size.begin(), size.end());
    CHECK(*hi - *lo <= 1);
  }
}

TEST_CASE("a shard K/N is parsed 1-based, and out-of-range or malformed text is refused", "[shard]") {
  const Shard s = parse_shard("3/8");
  CHECK(s.index == 3);
  CHECK(s.count == 8);
  CHECK(s.text() == "3/8");
  for (const char* bad : {"0/4", "5/4", "1/0", "a/4", "2", "2/", "/4", "-1/4", "1/4/5", "1/99999999", ""})
    CHECK_THROWS_AS(parse_shard(bad), InputError);
}

TEST_CASE("a shard job survives its JSON file, and a damaged one is refused naming the file", "[shard]") {
  const SweepPlan plan = small_plan();
  ShardJob j = job_of(plan, 4);
  j.overrides = {"--set detector.read_noise_e=3"};
  CHECK(ShardJob::from_json(j.to_json(), "x") == j);
  nlohmann::json bad = j.to_json();
  bad["names"] = {"../up"};
  CHECK_THROWS_WITH(ShardJob::from_json(bad, "w/shard.json"), Catch::Contains("w/shard.json") &&
                                                                   Catch::Contains("not a folder name"));
  bad = j.to_json();
  bad.erase("tasks");
  CHECK_THROWS_AS(ShardJob::from_json(bad, "w/shard.json"), InputError);
}

TEST_CASE("shards run apart and collected give every task bit for bit as one local run, in plan order", "[shard]") {
  const SweepPlan plan = small_plan();
  const ShardJob job = job_of(plan, 4);  // 6 tasks over 4 shards: 2, 2, 1, 1
  const fs::path root = fs::path(tmp_dir()) / "shards";
  fs::remove_all(root);
  const std::vector<const SweepPlan*> plans{&plan};
  std::vector<std::string> dirs;
  for (std::size_t k = 1; k <= 4; ++k) {
    dirs.push_back((root / std::to_string(k)).string());
    const ShardOutcome o = run_shard(job, plans, Shard{k, 4}, dirs.back());
    CHECK(o.owned == (k <= 2 ? 2u : 1u));
    CHECK(o.run == o.owned);
  }
  // Incomplete: one committed task removed.
  fs::remove(fs::path(dirs[1]) / "points" / "sw" / (plan.tasks[1].id + ".json"));
  {
    const ShardSet set = open_shards({root.string()}, "test");
    CHECK_THROWS_WITH(collect_shards(set, plans), Catch::Contains("shard 2 (") && Catch::Contains("lacks 1 of its 2"));
  }
  ShardOptions resume;
  resume.resume = true;
  const ShardOutcome again = run_shard(job, plans, Shard{2, 4}, dirs[1], resume);
  CHECK(again.resumed == 1);
  CHECK(again.run == 1);
  const ShardSet set = open_shards({dirs[3], dirs[0], dirs[2], dirs[1]}, "test");
  const auto tasks = collect_shards(set, plans);
  REQUIRE(tasks.size() == 1);
  REQUIRE(tasks[0].size() == plan.tasks.size());
  for (std::size_t t = 0; t < plan.tasks.size(); ++t) {
    const TaskResult local = task_from_json(nlohmann::json::parse(to_json(run_task(plan, plan.tasks[t])).dump()), "l");
    CHECK(tasks[0][t].metrics == local.metrics);
  }
  CHECK_THROWS_WITH(open_shards({root.string()}, "other"), Catch::Contains("made by starsim test, this is starsim other"));
  CHECK_THROWS_WITH(open_shards({dirs[0], dirs[1]}, "test"), Catch::Contains("shards 3, 4 of 4 are missing"));
}

TEST_CASE("Slurm scripts: the array within MaxArraySize, the throttle, the user's options, K from the array index",
          "[shard]") {
  SlurmRequest r;
  r.work = "/shared/w";
  r.binary = "/opt/starsim/bin/starsim";
  r.cwd = "/home/u/study";
  r.name = "starsim-s";
  r.shard_args = {"sweep", "s.toml", "--set", "psf.sigma_px=0.6"};
  r.merge_args = {"--out", "/shared/result"};
  r.tasks = 5000;
  CHECK(slurm_shard_count(r) == 100);
  r.max_array_size = 51;
  CHECK(slurm_shard_count(r) == 50);
  r.shards = 200;
  r.throttle = 8;
  r.cpus = 4;
  r.sbatch = {"--partition=long", "--time=02:00:00"};
  const SlurmScripts s = slurm_scripts(r);
  CHECK(s.shards == 50);
  REQUIRE(s.notes.size() == 1);
  CHECK_THAT(s.notes[0], Catch::Contains("MaxArraySize (51)"));
  CHECK_THAT(s.array, Catch::Contains("#SBATCH --array=1-50%8\n"));
  CHECK_THAT(s.array, Catch::Contains("#SBATCH --cpus-per-task=4\n"));
  CHECK_THAT(s.array, Catch::Contains("#SBATCH --partition=long\n"));
  CHECK_THAT(s.array, Catch::Contains("#SBATCH --output=/shared/w/log/shard-%a.log\n"));
  CHECK_THAT(s.array, Catch::Contains("k=${SLURM_ARRAY_TASK_ID:?"));
  CHECK_THAT(s.array, Catch::Contains("'/opt/starsim/bin/starsim' 'sweep' 's.toml' '--set' 'psf.sigma_px=0.6' "
                                      "--shard \"$k/50\" --out '/shared/w'/shard-\"$k\" --resume --threads 4 &"));
  CHECK_THAT(s.merge, Catch::Contains("exec '/opt/starsim/bin/starsim' merge '/shared/w' '--out' '/shared/result'"));
  CHECK_THAT(s.submit, Catch::Contains("--dependency=afterany:"));
  r.shards = 9000;
  r.tasks = 7;
  CHECK(slurm_scripts(r).shards == 7);
  r.sbatch = {"--array=1-3"};
  CHECK_THROWS_WITH(slurm_scripts(r), Catch::Contains("starsim writes --array itself"));
  r.sbatch = {"-o x.log"};
  CHECK_THROWS_AS(slurm_scripts(r), InputError);
  CHECK(shell_quote("it's") == "'it'\\''s'");
}
