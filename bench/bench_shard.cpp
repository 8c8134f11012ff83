// bench_shard: the 1000-point sweep of bench_sweep as N shards side by side
// plus merge, against the local run (issue 9, "Benchmark"). Not a test: it
// prints timings, the target (PASS/MISS) and the ratio, and exits 0.
//
// Timed side by side in one run, all as real `starsim` processes:
//   local   `starsim sweep sweep.toml --out local` (all cores)
//   shards  N processes `starsim sweep sweep.toml --shard K/N --out shards/K
//           --threads T` started together (what N Slurm array tasks of T cpus
//           do on one node), then `starsim merge shards --out merged`.
//           Target: shards + merge <= 1.15 x local; merged == local, byte for byte.
// Per-task overhead, printed: process start (`starsim --version`), load
// (a shard whose tasks are all committed: start, plan every point, read its
// committed tasks back), commit (one task's JSON written atomically).
// Each case runs --repeat times (default 2) alternately; the minimum counts.
// Usage: bench_shard [--points P] [--shards N] [--threads T] [--repeat R]
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "starsim/core/limits.h"
#include "starsim/io/output_dir.h"
#include "starsim/study/sweep_run.h"

#include "bench_sweep_files.h"

namespace fs = std::filesystem;
using namespace starsim;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

pid_t spawn(const std::vector<std::string>& args, const fs::path& cwd) {
  std::fflush(nullptr);  // nothing buffered is written twice by the child
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::chdir(cwd.c_str()) != 0) ::_exit(127);
    if (std::FILE* null = std::freopen("/dev/null", "w", stdout); !null) ::_exit(127);  // --version prints
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

bool wait_ok(pid_t pid) {
  int status = 0;
  return ::waitpid(pid, &status, 0) == pid && WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

// Wall time of the processes started together; false in `ok` if one failed.
double run_together(const std::vector<std::vector<std::string>>& cmds, const fs::path& cwd, bool& ok) {
  const double t0 = now();
  std::vector<pid_t> pids;
  for (const auto& c : cmds) pids.push_back(spawn(c, cwd));
  for (pid_t p : pids) ok = wait_ok(p) && ok;
  return now() - t0;
}

}  // namespace

int main(int argc, char** argv) {
  int points = 1000, shards = 4, threads = 1, repeat = 2;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--points") points = std::atoi(argv[i + 1]);
    else if (a == "--shards") shards = std::atoi(argv[i + 1]);
    else if (a == "--threads") threads = std::atoi(argv[i + 1]);
    else if (a == "--repeat") repeat = std::atoi(argv[i + 1]);
  }
  const std::string cli = STARSIM_CLI;
  const fs::path dir = fs::temp_directory_path() / ("starsim-bench-shard-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  bench::write_bench_sweep(dir, points);
  std::printf("bench_shard: %d points (bench_sweep's sweep), %d shards x %d thread(s) side by side + merge, "
              "against the local run on all %u cores; best of %d\n",
              points, shards, threads, std::max(1u, std::thread::hardware_concurrency()), repeat);

  double t_local = 1e300, t_shards = 1e300, t_merge = 1e300, t_sum = 1e300;
  std::vector<double> per_shard(std::size_t(shards), 0.0);
  bool ok = true;
  for (int rep = 0; rep < repeat; ++rep) {
    fs::remove_all(dir / "shards");
    fs::remove_all(dir / "merged");
    t_local = std::min(t_local, run_together({{cli, "sweep", "sweep.toml", "--out", "local", "-q"}}, dir, ok));
    std::vector<std::vector<std::string>> cmds;
    for (int k = 1; k <= shards; ++k)
      cmds.push_back({cli, "sweep", "sweep.toml", "--shard", std::to_string(k) + "/" + std::to_string(shards), "--out",
                      "shards/" + std::to_string(k), "--threads", std::to_string(threads), "-q"});
    const double ts = run_together(cmds, dir, ok);
    const double tm = run_together({{cli, "merge", "shards", "--out", "merged", "-q"}}, dir, ok);
    t_shards = std::min(t_shards, ts);
    t_merge = std::min(t_merge, tm);
    t_sum = std::min(t_sum, ts + tm);
  }
  const bool same = std::system(("diff -r '" + (dir / "local").string() + "' '" + (dir / "merged").string() +
                                 "' > /dev/null").c_str()) == 0;

  // Per-task overhead.
  std::vector<double> starts;
  for (int i = 0; i < 5; ++i) starts.push_back(run_together({{cli, "--version"}}, dir, ok));
  std::sort(starts.begin(), starts.end());
  std::vector<double> loads;
  for (int i = 0; i < 3; ++i)
    loads.push_back(run_together({{cli, "sweep", "sweep.toml", "--shard", "1/" + std::to_string(shards), "--out",
                                   "shards/1", "--resume", "-q"}},
                                 dir, ok));
  std::sort(loads.begin(), loads.end());
  const std::string task_json = [&] {
    for (const auto& e : fs::directory_iterator(dir / "shards" / "1" / "points" / "sweep"))
      return read_text_file(e.path(), 1 << 20, "task");
    return std::string();
  }();
  fs::create_directories(dir / "commit");
  const int commits = 1000;
  const double t0 = now();
  for (int i = 0; i < commits; ++i) io::write_text_atomic(dir / "commit" / (std::to_string(i) + ".json"), task_json);
  const double t_commit = (now() - t0) / commits;

  const double ratio = t_sum / t_local;
  std::printf("  local    %8.2f s  (one process, %d points)\n", t_local, points);
  std::printf("  shards   %8.2f s  (%d processes side by side)\n", t_shards, shards);
  std::printf("  merge    %8.2f s  (plan, read %d committed tasks, reduce, write the folder)\n", t_merge, points);
  std::printf("  ratio    (shards + merge) / local = %.3f                 target <= 1.15  %s\n", ratio,
              ratio <= 1.15 ? "PASS" : "MISS");
  std::printf("  merged folder %s the local one\n", same ? "byte-identical to" : "DIFFERS from");
  std::printf("  overhead per array task: start %.1f ms (starsim --version), start + load %.1f ms (plan %d points, "
              "read back %d committed tasks); commit %.3f ms per task (%zu-byte JSON, atomic)\n",
              starts[2] * 1e3, loads[1] * 1e3, points, (points + shards - 1) / shards, t_commit * 1e3,
              task_json.size());
  if (!ok) std::printf("  a process FAILED: the figures above are not valid\n");
  fs::remove_all(dir);
  return 0;
}
