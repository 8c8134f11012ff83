// Shards, merge and Slurm scripts on the command line (commands.h; the
// machinery is in study/shard.h and study/slurm.h).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "commands.h"
#include "starsim/core/error.h"
#include "starsim/io/output_dir.h"
#include "starsim/study/shard.h"
#include "starsim/study/slurm.h"
#include "starsim/study/sweep_run.h"

#ifndef STARSIM_VERSION
#define STARSIM_VERSION "unknown"
#endif

namespace starsim::cli {

namespace fs = std::filesystem;
using namespace starsim::study;

namespace {

fs::path self_exe() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw OutputError("/proc/self/exe: cannot find this starsim executable: " + ec.message());
  return p;
}

fs::path absolute_of(const std::string& p) { return fs::absolute(fs::path(p)).lexically_normal(); }

// A folder name for study i of a regression suite: "01-table1".
std::string study_folder(std::size_t i, const std::string& name) {
  const std::string n = std::to_string(i + 1);
  return (n.size() < 2 ? "0" + n : n) + "-" + name;
}

struct Studies {  // what a job's studies give its header
  std::vector<std::string> names, fingerprints;
  std::vector<std::size_t> tasks;
  std::vector<const SweepPlan*> plans;
};

Studies of_sweep(const SweepPlan& plan) {
  return {{fs::path(plan.spec.file).stem().string()}, {sweep_fingerprint(plan.spec)}, {plan.tasks.size()}, {&plan}};
}
Studies of_suite(const Suite& suite) {
  Studies s;
  for (std::size_t i = 0; i < suite.specs.size(); ++i) {
    s.names.push_back(study_folder(i, suite.specs[i].name));
    s.fingerprints.push_back(regress_fingerprint(suite.specs[i]));
    s.tasks.push_back(suite.plans[i].tasks.size());
    s.plans.push_back(&suite.plans[i]);
  }
  return s;
}

ShardJob make_job(const std::string& command, const std::vector<std::string>& files, const OverrideArgs& ov,
                  const Studies& st, std::size_t shards) {
  ShardJob j;
  j.command = command;
  j.version = build_version();
  j.cwd = fs::current_path().string();
  j.files = files;
  j.overrides = ov.origins();
  j.names = st.names;
  j.fingerprints = st.fingerprints;
  j.tasks = st.tasks;
  j.shards = shards;
  return j;
}

int run_one_shard(const ShardJob& job, const Studies& st, const ScaleOut& so, const std::string& out,
                  Console& console) {
  if (out.empty()) throw InputError("--shard: --out SHARD_FOLDER is required (the shard's committed tasks go there)");
  const Shard shard = parse_shard(so.shard);
  ShardOptions opt;
  opt.force = so.force;
  opt.resume = so.resume;
  opt.monitor = console.monitor(job.command + " shard " + shard.text());
  const ShardOutcome o = run_shard(job, st.plans, shard, out, opt);
  console.finish();
  console.out(o.summary);
  return 0;
}

// Writes WORK/{array.sbatch, merge.sbatch, submit.sh} and WORK/log; shard
// folders there from another job are refused (or, with --force, removed).
int write_slurm(const std::string& command, const std::vector<std::string>& files, const OverrideArgs& ov,
                const Studies& st, std::vector<std::string> shard_args, std::vector<std::string> merge_args,
                const ScaleOut& so, Console& console) {
  const fs::path work = absolute_of(so.slurm);
  if (work.string().find_first_of(" \t\n\r'\"\\$`") != std::string::npos)
    throw InputError("--slurm '" + so.slurm + "': the folder's path goes into #SBATCH lines, which cannot quote it: "
                     "choose a path without spaces, quotes, backslashes, '$' or '`'");
  SlurmRequest r;
  r.work = work.string();
  r.binary = self_exe().string();
  r.cwd = fs::current_path().string();
  std::string name = "starsim-" + (st.names.size() == 1 ? st.names[0] : std::string("regress"));
  for (char& c : name)
    if (!std::isalnum((unsigned char)c) && c != '-' && c != '_' && c != '.') c = '_';
  r.name = name;
  r.shard_args = std::move(shard_args);
  r.merge_args = std::move(merge_args);
  for (auto t : st.tasks) r.tasks += t;
  r.shards = so.shards;
  r.throttle = so.throttle;
  r.cpus = so.threads > 0 ? so.threads : 1;
  r.sbatch = so.sbatch;
  check_sbatch_options(so.sbatch);
  const std::size_t max = query_max_array_size();
  r.max_array_size = max ? max : 1001;
  if (!max) console.monitor("slurm").warning("scontrol did not answer (not on a Slurm login node?): assuming "
                                             "MaxArraySize = 1001, Slurm's default");
  const SlurmScripts s = slurm_scripts(r);
  for (const auto& n : s.notes) console.monitor("slurm").warning(n);

  std::error_code ec;
  if (fs::exists(work, ec) && !fs::is_directory(work, ec)) throw InputError(work.string() + ": is not a folder");
  // Shard folders of another job (another sweep, --set, shard count or binary) would make every
  // array task fail: refuse now. Those of this job stay: resubmitting resumes them.
  const ShardJob job = make_job(command, files, ov, st, s.shards);
  std::vector<fs::path> stale;
  if (fs::is_directory(work, ec))
    for (const auto& e : fs::directory_iterator(work, ec)) {
      if (!e.is_directory(ec) || !fs::exists(e.path() / "shard.json", ec)) continue;
      bool same = false;
      try {
        same = read_shard_job(e.path().string()) == job;
      } catch (const InputError&) {
      }
      if (!same) stale.push_back(e.path());
    }
  if (!stale.empty() && !so.force)
    throw InputError(stale[0].string() + ": a shard folder of another job (" + std::to_string(stale.size()) +
                     " in " + work.string() + "): give another --slurm folder, or --force to remove them");
  for (const auto& p : stale) fs::remove_all(p, ec);
  fs::create_directories(work / "log", ec);
  if (ec) throw OutputError((work / "log").string() + ": cannot create the folder: " + ec.message());
  io::write_text_atomic(work / "array.sbatch", s.array);
  io::write_text_atomic(work / "merge.sbatch", s.merge);
  io::write_text_atomic(work / "submit.sh", s.submit);
  fs::permissions(work / "submit.sh", fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                  fs::perm_options::add, ec);
  console.out("wrote a Slurm job array of " + std::to_string(s.shards) + " shards (" + std::to_string(r.tasks) +
              " tasks, about " + std::to_string((r.tasks + s.shards - 1) / s.shards) + " per shard" +
              (r.throttle ? ", at most " + std::to_string(r.throttle) + " at once" : std::string()) +
              ") and its merge job to " + work.string() + "\nsubmit with: bash " + (work / "submit.sh").string() +
              "\n");
  return 0;
}

}  // namespace

void check_scale_out_options(const ScaleOut& so) {
  if (!so.shard.empty() && !so.slurm.empty()) throw InputError("--shard and --slurm: give one (the array task gives --shard)");
  if (so.slurm.empty() && (so.shards || so.throttle || !so.sbatch.empty()))
    throw InputError("--shards, --throttle and --sbatch describe a Slurm array: give --slurm WORK too");
  if (!so.slurm.empty() && so.resume)
    throw InputError("--slurm --resume: the array tasks always resume; submit again to finish a job");
}

std::string build_version() {
  static const std::string v = [] {
    std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a 64 of the executable
    std::ifstream in(self_exe(), std::ios::binary);
    std::vector<char> buf(1 << 20);
    while (in) {
      in.read(buf.data(), std::streamsize(buf.size()));
      for (std::streamsize i = 0; i < in.gcount(); ++i) h = (h ^ (unsigned char)buf[std::size_t(i)]) * 0x100000001b3ULL;
    }
    char b[64];
    std::snprintf(b, sizeof b, "%s build %016llx", STARSIM_VERSION, (unsigned long long)h);
    return std::string(b);
  }();
  return v;
}

int sweep_scale_out(const std::string& file, const OverrideArgs& ov, const std::string& out, const ScaleOut& so,
                    Console& console) {
  check_scale_out_options(so);
  const SweepSpec spec = load_sweep(file, ov.parsed());
  if (!so.shard.empty()) {  // only the points this shard runs are loaded
    const Shard shard = parse_shard(so.shard);
    const SweepPlan plan = plan_sweep(spec, shard_points(shard, 0, spec.replicates));
    const Studies st = of_sweep(plan);
    return run_one_shard(make_job("sweep", {file}, ov, st, shard.count), st, so, out, console);
  }
  const SweepPlan plan = plan_sweep(spec);
  const Studies st = of_sweep(plan);
  if (out.empty()) throw InputError("sweep --slurm: --out RESULT is required (where the merge job puts the result)");
  std::vector<std::string> args{"sweep", file};
  for (const auto& a : ov.args()) args.push_back(a);
  std::vector<std::string> merge_args{"--out", absolute_of(out).string()};
  if (so.force) merge_args.push_back("--force");
  return write_slurm("sweep", {file}, ov, st, args, merge_args, so, console);
}

int regress_scale_out(const std::vector<std::string>& given, const OverrideArgs& ov, const std::string& out,
                      bool update, const std::string& junit, const ScaleOut& so, Console& console) {
  check_scale_out_options(so);
  if (update && !ov.empty())
    throw InputError("regress --update: --set/--unset would make a baseline the study file does not describe; put "
                     "the overrides in the study's [regress] set");
  const std::vector<std::string> files = suite_files(given);
  if (!so.shard.empty()) {
    if (update || !junit.empty())
      throw InputError("regress --shard: --update and --junit belong to the merge (starsim merge DIR... --junit F)");
    const Shard shard = parse_shard(so.shard);
    const Suite suite = load_suite(files, ov.parsed(), BaselineUse::None, &shard);
    const Studies st = of_suite(suite);
    return run_one_shard(make_job("regress", files, ov, st, shard.count), st, so, out, console);
  }
  if (!out.empty()) throw InputError("regress --slurm: --out is not used (the merge job prints the comparison; "
                                     "--junit FILE writes it as XML)");
  // Baselines checked now, on the login node, as the merge will.
  const Suite suite = load_suite(files, ov.parsed(), update ? BaselineUse::Update : BaselineUse::Compare);
  for (const auto& spec : suite.specs)
    if (spec.fieldgrid)
      throw InputError(spec.file + ": a field-grid study runs whole, not as a Slurm array: run it with `starsim "
                       "regress " + spec.file + "`");
  const Studies st = of_suite(suite);
  std::vector<std::string> args{"regress"};
  for (const auto& f : files) args.push_back(f);
  for (const auto& a : ov.args()) args.push_back(a);
  std::vector<std::string> merge_args;
  if (update) merge_args.push_back("--update");
  if (!junit.empty()) merge_args.insert(merge_args.end(), {"--junit", absolute_of(junit).string()});
  return write_slurm("regress", files, ov, st, args, merge_args, so, console);
}

int merge(const std::vector<std::string>& dirs_given, const std::string& out_given, bool force,
          const std::string& junit_given, bool update, Console& console) {
  // Paths of this command line are taken before moving to the job's working directory.
  std::vector<std::string> dirs;
  for (const auto& d : dirs_given) dirs.push_back(absolute_of(d).string());
  const std::string out = out_given.empty() ? "" : absolute_of(out_given).string();
  const std::string junit = junit_given.empty() ? "" : absolute_of(junit_given).string();
  const ShardSet set = open_shards(dirs, build_version());
  const ShardJob& job = set.job;
  std::error_code ec;
  fs::current_path(job.cwd, ec);
  if (ec) throw InputError(job.cwd + ": the shards' working directory cannot be entered here (" + ec.message() +
                           "): merge where the study files are at the same path");
  OverrideArgs ov;
  for (const auto& o : job.overrides) {
    if (o.rfind("--unset ", 0) == 0) ov.unsets.push_back(o.substr(8));
    else if (o.rfind("--set ", 0) == 0) ov.sets.push_back(o.substr(6));
    else throw InputError(set.dirs[0] + "/shard.json: key 'overrides': '" + o + "' is not --set or --unset");
  }
  auto check_same = [&](const Studies& now) {
    for (std::size_t i = 0; i < now.fingerprints.size(); ++i)
      if (now.fingerprints[i] != job.fingerprints[i] || now.names[i] != job.names[i])
        throw InputError(job.files[i] + ": changed since the shards ran (it, its base scenario or its sweep file "
                         "differs from what " + set.dirs[0] + " recorded): rerun the shards");
  };
  if (job.command == "sweep") {
    if (!junit.empty() || update) throw InputError("merge: --junit and --update are for regress shards; these are a sweep's");
    if (out.empty()) throw InputError("merge: --out RESULT is required for a sweep's shards");
    if (job.files.size() != 1) throw InputError(set.dirs[0] + "/shard.json: a sweep job has one file");
    const SweepPlan plan = plan_sweep(load_sweep(job.files[0], ov.parsed()));
    const Studies st = of_sweep(plan);
    check_same(st);
    auto tasks = collect_shards(set, st.plans);
    // The merged folder is the local run's, byte for byte: it records that run's command line.
    std::vector<std::string> line{"starsim", "sweep", job.files[0]};
    for (const auto& o : job.overrides) {
      const std::size_t sp = o.find(' ');
      line.push_back(o.substr(0, sp));
      line.push_back(o.substr(sp + 1));
    }
    io::set_recorded_command_line(line);
    io::OutputDir folder(out, {force, "sweep"});
    const std::string summary = commit_sweep(plan, tasks[0], folder);
    console.out(summary);
    return 0;
  }
  if (job.command != "regress") throw InputError(set.dirs[0] + "/shard.json: unknown command '" + job.command + "'");
  if (!out.empty()) throw InputError("merge: --out is for a sweep's shards; these are regress shards (use --junit)");
  if (update && !ov.empty())
    throw InputError("merge --update: the shards ran with --set/--unset, which a baseline cannot record");
  const Suite suite = load_suite(job.files, ov.parsed(), update ? BaselineUse::Update : BaselineUse::Compare);
  const Studies st = of_suite(suite);
  check_same(st);
  const auto tasks = collect_shards(set, st.plans);
  const Monitor notes = console.monitor("merge");
  return finish_suite(
      suite,
      [&](std::size_t i) {
        const SweepResults r = reduce_sweep(suite.plans[i], tasks[i]);
        for (const auto& n : r.notes) notes.note(n);
        return baseline_from_results(suite.specs[i], suite.plans[i], r.results, STARSIM_VERSION);
      },
      update, junit, console);
}

}  // namespace starsim::cli
