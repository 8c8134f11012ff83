// Slurm job-array scripts for a sharded job (slurm.h).
#include "starsim/study/slurm.h"

#include <cstdio>
#include <memory>
#include <sstream>

#include "starsim/core/error.h"

namespace starsim::study {

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::size_t slurm_shard_count(const SlurmRequest& r) {
  std::size_t n = r.tasks < 100 ? r.tasks : 100;
  if (r.max_array_size > 1 && n > r.max_array_size - 1) n = r.max_array_size - 1;
  return n < 1 ? 1 : n;
}

namespace {

std::string join_quoted(const std::vector<std::string>& args) {
  std::string s;
  for (const auto& a : args) {
    s += ' ';
    s += shell_quote(a);
  }
  return s;
}

void header(std::ostringstream& o, const SlurmRequest& r, const std::string& what) {
  o << "#!/bin/bash\n"
    << "# " << what << ", written by `starsim " << (r.shard_args.empty() ? "" : r.shard_args[0]) << " --slurm`.\n";
}

}  // namespace

void check_sbatch_options(const std::vector<std::string>& options) {
  for (const auto& opt : options) {
    if (opt.empty() || opt[0] != '-' || opt.find_first_of("\n\r") != std::string::npos)
      throw InputError("--sbatch '" + opt + "': give one sbatch option, e.g. --sbatch=--partition=long");
    for (const char* own : {"--array", "-a", "--output", "-o", "--error", "-e", "--dependency", "-d",
                            "--open-mode", "--cpus-per-task", "-c"})
      if (opt == own || opt.rfind(std::string(own) + "=", 0) == 0 ||
          (std::string(own).size() == 2 && opt.rfind(own, 0) == 0))
        throw InputError("--sbatch '" + opt + "': starsim writes " + own + " itself (cpus: --threads; array: "
                         "--shards, --throttle)");
  }
}

SlurmScripts slurm_scripts(const SlurmRequest& r) {
  SlurmScripts s;
  const std::size_t limit = r.max_array_size > 1 ? r.max_array_size - 1 : 1;
  s.shards = r.shards ? r.shards : slurm_shard_count(r);
  if (s.shards > r.tasks) {
    std::string note = "--shards ";
    note += std::to_string(s.shards) + ": the job has " + std::to_string(r.tasks) + " tasks, so as many shards";
    s.notes.push_back(note);
    s.shards = r.tasks;
  }
  if (s.shards > limit) {
    s.notes.push_back(std::to_string(s.shards) + " shards exceed the cluster's MaxArraySize (" +
                      std::to_string(r.max_array_size) + "): using " + std::to_string(limit) + ", about " +
                      std::to_string((r.tasks + limit - 1) / limit) + " tasks each");
    s.shards = limit;
  }
  if (s.shards < 1) s.shards = 1;
  check_sbatch_options(r.sbatch);
  const std::string n = std::to_string(s.shards);
  const std::string bin = shell_quote(r.binary), cwd = shell_quote(r.cwd), work = shell_quote(r.work);
  const std::string cpus = std::to_string(r.cpus);

  std::ostringstream a;
  header(a, r, "Slurm job array: shard K of " + n + " in array task K");
  a << "#SBATCH --job-name=" << r.name << "\n"
    << "#SBATCH --array=1-" << n;
  if (r.throttle) a << '%' << r.throttle;
  a << "\n"
    << "#SBATCH --cpus-per-task=" << cpus << "\n"
    << "#SBATCH --output=" << r.work << "/log/shard-%a.log\n"
    << "#SBATCH --open-mode=append\n"
    << "#SBATCH --requeue\n"
    << "#SBATCH --signal=B:USR1@120\n";
  for (const auto& opt : r.sbatch) a << "#SBATCH " << opt << "\n";
  a << "set -u\n"
    << "cd " << cwd << " || exit 2\n"
    << "k=${SLURM_ARRAY_TASK_ID:?submit this script with sbatch: it is a job array}\n"
    << "echo \"starsim shard $k/" << n << " on $(hostname), start ${SLURM_RESTART_COUNT:-0}\"\n"
    << bin << join_quoted(r.shard_args) << " --shard \"$k/" << n << "\" --out " << work
    << "/shard-\"$k\" --resume --threads " << cpus << " &\n"
    << "pid=$!\n"
    << "# 120 s before the time limit: requeue. Slurm then stops this task (SIGTERM: starsim exits, its\n"
    << "# committed tasks in place) and the requeued one resumes from them. scancel and preemption send\n"
    << "# SIGTERM to starsim directly.\n"
    << "trap 'scontrol requeue \"${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}\"' USR1\n"
    << "trap 'kill -TERM \"$pid\" 2>/dev/null' TERM\n"
    << "while true; do\n"
    << "  wait \"$pid\"; rc=$?\n"
    << "  kill -0 \"$pid\" 2>/dev/null || break  # wait was only interrupted by a trapped signal\n"
    << "done\n"
    << "exit \"$rc\"\n";
  s.array = a.str();

  std::ostringstream m;
  header(m, r, "Slurm merge job: reduces the " + n + " shards once the array has ended");
  m << "#SBATCH --job-name=" << r.name << "-merge\n"
    << "#SBATCH --cpus-per-task=" << cpus << "\n"
    << "#SBATCH --output=" << r.work << "/log/merge.log\n"
    << "#SBATCH --open-mode=append\n";
  for (const auto& opt : r.sbatch) m << "#SBATCH " << opt << "\n";
  m << "set -u\n"
    << "cd " << cwd << " || exit 2\n"
    << "exec " << bin << " merge " << work << join_quoted(r.merge_args) << " --threads " << cpus << "\n";
  s.merge = m.str();

  std::ostringstream u;
  header(u, r, "Submits the array and its merge job");
  u << "# afterany: the merge waits for every array task, requeued ones included; it refuses\n"
    << "# incomplete shards itself, naming them.\n"
    << "set -euo pipefail\n"
    << "here=" << work << "\n"
    << "array=$(sbatch --parsable \"$here/array.sbatch\")\n"
    << "array=${array%%;*}\n"
    << "merge=$(sbatch --parsable --dependency=afterany:\"$array\" \"$here/merge.sbatch\")\n"
    << "merge=${merge%%;*}\n"
    << "echo \"submitted: array job $array (" << n << " tasks), merge job $merge; logs in $here/log\"\n";
  s.submit = u.str();
  return s;
}

std::size_t query_max_array_size() {
  std::unique_ptr<FILE, int (*)(FILE*)> p(::popen("scontrol show config 2>/dev/null", "r"), ::pclose);
  if (!p) return 0;
  char line[512];
  std::size_t v = 0;
  while (std::fgets(line, sizeof line, p.get())) {
    unsigned long n = 0;
    if (std::sscanf(line, "MaxArraySize = %lu", &n) == 1) v = n;
  }
  return v;
}

}  // namespace starsim::study
