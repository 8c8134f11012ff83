#pragma once
// A sharded job (shard.h) as a Slurm job array plus a dependent merge job.
// `starsim sweep|regress ... --slurm WORK` writes into WORK (shared storage):
//
//   array.sbatch   #SBATCH --array=1-N[%T]: array task K runs
//                  `starsim ... --shard K/N --out WORK/shard-K --resume`
//                  (K from SLURM_ARRAY_TASK_ID), its log in WORK/log/shard-K.log
//                  (appended across requeues); --requeue, so a preempted task
//                  comes back and resumes from its committed tasks; near the
//                  time limit (--signal=B:USR1@120) it requeues itself
//   merge.sbatch   `starsim merge WORK ...`, log in WORK/log/merge.log
//   submit.sh      sbatch the array, then the merge with
//                  --dependency=afterany:ARRAY (merge itself refuses
//                  incomplete shards, naming them, so a failed task never
//                  yields a partial result, and a requeued one is waited for)
//
// Paths in the scripts are absolute (binary, working directory, WORK):
// compute nodes must see them at the same place.
#include <cstddef>
#include <string>
#include <vector>

namespace starsim::study {

struct SlurmRequest {
  std::string work;                     // absolute folder for scripts, logs and shard folders
  std::string binary;                   // absolute path of the starsim executable
  std::string cwd;                      // absolute working directory of the tasks
  std::string name = "starsim";         // job name
  std::vector<std::string> shard_args;  // e.g. {"sweep", "s.toml", "--set", "k=v"}
  std::vector<std::string> merge_args;  // after `merge WORK`, e.g. {"--out", "/abs/result"}
  std::size_t tasks = 0;                // the job's tasks (points x replicates, all studies)
  std::size_t shards = 0;               // array tasks wanted (0: automatic)
  std::size_t throttle = 0;             // at most this many array tasks at once (0: no limit)
  int cpus = 1;                         // --cpus-per-task and --threads of every task
  std::vector<std::string> sbatch;      // extra sbatch options for both jobs ("--partition=x")
  std::size_t max_array_size = 1001;    // the cluster's MaxArraySize (indices < it)
};

// The automatic array size: at most 100 tasks, at most one per job task, and
// below MaxArraySize.
std::size_t slurm_shard_count(const SlurmRequest& r);

struct SlurmScripts {
  std::size_t shards = 0;  // N, after the limits
  std::string array, merge, submit;
  std::vector<std::string> notes;  // e.g. the shard count lowered to MaxArraySize - 1
};
// The three scripts' text (shards = slurm_shard_count unless r.shards is
// given, then lowered to the limits with a note). InputError for a throttle
// or an sbatch option that cannot be written into a script.
SlurmScripts slurm_scripts(const SlurmRequest& r);

// InputError for an option starsim writes itself (--array, --output, ...) or
// that is not one option.
void check_sbatch_options(const std::vector<std::string>& options);

// MaxArraySize from `scontrol show config` (SLURM_CONF respected); 0 when
// scontrol is not there or does not answer.
std::size_t query_max_array_size();

// Single-quoted for a POSIX shell.
std::string shell_quote(const std::string& s);

}  // namespace starsim::study
