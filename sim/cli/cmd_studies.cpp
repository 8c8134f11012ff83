// The commands over many runs: sweep, regress, merge (command.h; their work
// is in regress_cmd.cpp and scale_out.cpp).
#include <memory>

#include "command.h"
#include "starsim/study/sweep.h"
#include "starsim/study/sweep_run.h"

namespace starsim::cli {

namespace {

struct SweepArgs {
  std::string file;
  bool resume = false;
  ScaleOut scale;
};

const Registrar sweep{
    {.name = "sweep",
     .help = "sweep error sources: one micro-step experiment per point, collected",
     .order = 70,
     .takes = Command::kOut | Command::kForce | Command::kOverrides,
     .out_help = "output folder (replaced as a whole when the sweep finishes)",
     .force_help = "replace a non-empty --out folder that is not a starsim run, and discard old checkpoints",
     .declare = [](CLI::App& a) {
       auto s = std::make_shared<SweepArgs>();
       a.add_option("sweep", s->file, "sweep TOML file with a [sweep] section (scenarios/sweeps/)")->required();
       a.add_flag("--resume", s->resume, "finish an interrupted sweep from its checkpoints");
       add_scale_options(a, s->scale);
       return [s](Common& c) {
         s->scale.threads = c.threads, s->scale.force = c.force, s->scale.resume = s->resume;
         if (!s->scale.shard.empty()) set_interrupt_note("the shard's committed tasks are kept (--resume finishes it)");
         else if (s->scale.slurm.empty())
           set_interrupt_note("the finished tasks are kept (the same command with --resume finishes the sweep)");
         if (s->scale.active()) return sweep_scale_out(s->file, c.override_args, c.out, s->scale, *c.console);
         if (c.out.empty()) throw InputError("sweep: --out FOLDER is required");
         check_scale_out_options(s->scale);
         const auto plan = study::plan_sweep(study::load_sweep(s->file, c.overrides));
         study::SweepOptions opt;
         opt.force = c.force;
         opt.resume = s->resume;
         opt.monitor = c.console->monitor("sweep");
         const auto outcome = study::run_sweep(plan, c.out, opt);
         c.console->finish();
         c.console->out(outcome.summary);
         return 0;
       };
     }}};

struct RegressArgs {
  std::vector<std::string> files;
  std::string junit;
  bool update = false, resume = false;
  ScaleOut scale;
};

const Registrar regress{
    {.name = "regress",
     .help = "rerun regression studies and compare with their baselines (exit 3 on a regression)",
     .order = 80,
     .takes = Command::kOut | Command::kForce | Command::kOverrides,
     .out_help = "--shard: the shard's folder",
     .force_help = "--shard, --slurm: discard shard folders of another job",
     .declare = [](CLI::App& a) {
       auto r = std::make_shared<RegressArgs>();
       a.add_option("baselines", r->files,
                    "regression studies (STUDY.toml or STUDY.baseline.toml; default: scenarios/regress/*.toml)");
       a.add_flag("--update", r->update, "rewrite the baselines from the current code and print every changed number");
       a.add_option("--junit", r->junit, "also write the results as JUnit XML to this file");
       a.add_flag("--resume", r->resume, "--shard: finish the shard from its committed tasks");
       add_scale_options(a, r->scale);
       return [r](Common& c) {
         r->scale.threads = c.threads, r->scale.force = c.force, r->scale.resume = r->resume;
         if (!r->scale.shard.empty()) set_interrupt_note("the shard's committed tasks are kept (--resume finishes it)");
         if (r->scale.active())
           return regress_scale_out(r->files, c.override_args, c.out, r->update, r->junit, r->scale, *c.console);
         if (!c.out.empty() || r->resume || c.force || r->scale.shards || r->scale.throttle || !r->scale.sbatch.empty())
           throw InputError("regress: --out, --resume, --force, --shards, --throttle and --sbatch go with "
                            "--shard K/N or --slurm WORK");
         return run_regress(r->files, c.override_args, r->update, r->junit, *c.console);
       };
     }}};

struct MergeArgs {
  std::vector<std::string> dirs;
  std::string junit;
  bool update = false;
};

const Registrar merge_command{
    {.name = "merge",
     .help = "reduce the shards of a sweep or regress job into the local run's result",
     .order = 90,
     .takes = Command::kOut | Command::kForce,
     .out_help = "a sweep's result folder (replaced as a whole)",
     .declare = [](CLI::App& a) {
       auto m = std::make_shared<MergeArgs>();
       a.add_option("shards", m->dirs, "shard folders, or folders holding them (a --slurm WORK folder)")->required();
       a.add_option("--junit", m->junit, "regress shards: also write the results as JUnit XML to this file");
       a.add_flag("--update", m->update, "regress shards: rewrite the baselines and print every changed number");
       return [m](Common& c) { return merge(m->dirs, c.out, c.force, m->junit, m->update, *c.console); };
     }}};

}  // namespace

}  // namespace starsim::cli
