// starsim command line: the common options, then one registered command
// (command.h; the commands are in cmd_*.cpp), its errors as exit codes.
//
// Exit codes: 0 success; 3 a regression (starsim regress); 2 bad input or command line (one line
// "starsim: error: ..." on stderr, nothing written); 1 an output could not
// be written (disk full, file-size limit, permissions) or an internal error;
// 128 + N when stopped by signal N (SIGINT 130, SIGTERM 143, SIGHUP 129),
// after the run's partial output has been removed.
// stderr: warnings ("starsim: warning: ..."), progress with rate and ETA when
// it is a terminal, timings with -v; -q keeps only errors and warnings.
#include <CLI/CLI.hpp>
#include <tbb/global_control.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <thread>

#include "command.h"
#include "starsim/core/error.h"
#include "starsim/core/parallel.h"
#include "starsim/io/output_dir.h"
#include "starsim/scene/overrides.h"

#ifndef STARSIM_VERSION
#define STARSIM_VERSION "unknown"
#endif

namespace {

using starsim::cli::Command;

// SIGINT/SIGTERM/SIGHUP are blocked in every thread and taken by one thread
// with sigwait(): it removes the staging folders of the running outputs,
// prints one line and exits 128 + N. (No work in a signal handler.)
void start_signal_thread() {
  static sigset_t set;
  sigemptyset(&set);
  for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&set, s);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);  // before TBB starts its workers: they inherit it
  std::thread([] {
    int sig = 0;
    if (sigwait(&set, &sig) != 0) return;
    starsim::io::abandon_all_outputs();
    const char* name = sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "SIGHUP";
    // On a terminal, the progress line is cleared first; a log gets exactly one line.
    std::fprintf(stderr, "%sstarsim: interrupted by %s: %s\n", ::isatty(2) == 1 ? "\r\033[K" : "", name,
                 starsim::cli::interrupt_note());
    std::_Exit(128 + sig);
  }).detach();
  // A file-size limit (ulimit -f) must make write() fail with EFBIG, which the
  // writers report, instead of killing the process with a half-written file.
  std::signal(SIGXFSZ, SIG_IGN);
}

// One line: CLI11's messages can span lines.
std::string one_line(std::string s) {
  for (auto& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

int error(const std::string& what, int code) {
  std::cerr << "starsim: error: " << one_line(what) << "\n";
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  start_signal_thread();
  CLI::App app{"starsim: physics-based star image simulator for star-sensor engineering"};
  app.set_version_flag("--version", std::string("starsim ") + STARSIM_VERSION);
  app.require_subcommand(1);

  starsim::cli::Common common;
  std::string threads_text;  // checked by starsim::parse_thread_count, as pystarsim's threads=
  bool quiet = false, verbose = false;
  auto add_common = [&](CLI::App* a) {
    a->add_option("--threads", threads_text, "worker threads 0..1024 (0 = all cores); results do not depend on it");
    a->add_flag("-q,--quiet", quiet, "only errors and warnings on stderr, nothing on stdout");
    a->add_flag("-v,--verbose", verbose, "timings on stderr");
  };
  add_common(&app);
  // The scenario-key options (--frames, --seed, --format, --attitudes) of
  // scene::key_options(), each an override of its key: "command --name" -> value.
  std::map<std::string, std::optional<std::string>> key_values;
  std::vector<std::pair<CLI::App*, std::function<int(starsim::cli::Common&)>>> runs;
  std::string names;
  for (const Command& c : starsim::cli::commands()) {
    CLI::App* a = app.add_subcommand(c.name, c.help);
    names += (names.empty() ? "" : ", ") + std::string(c.name);
    auto run = c.declare(*a);
    if (c.takes & Command::kOut) a->add_option("--out", common.out, c.out_help);
    for (const auto& o : starsim::scene::key_options())
      if (a->get_name() == o.command)
        a->add_option(std::string("--") + o.name, key_values[a->get_name() + " --" + o.name],
                      std::string(o.help) + " (the same as --set " + o.key + (o.list ? "=[...]" : "=...") + ")");
    if (c.takes & Command::kForce) a->add_flag("--force", common.force, c.force_help);
    if (c.takes & Command::kPrintDefault) a->add_flag("--print-default", common.print_default, c.print_default_help);
    if (c.takes & Command::kOverrides) {
      a->add_option("--unset", common.override_args.unsets,
                    "remove a key the scenario file sets, before the --set overrides (e.g. --unset "
                    "microstep.electrons --set microstep.peak_full_scale=2); repeatable")
          ->take_all();
      a->add_option("--set", common.override_args.sets,
                    "override a scenario key, validated like the file: KEY=VALUE (a TOML value; a bare word is a "
                    "string), e.g. --set psf.sigma_px=1.2 --set 'microstep.run[name=edge_x].tilt_deg=7'; repeatable")
          ->take_all();
    }
    add_common(a);
    runs.emplace_back(a, std::move(run));
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string msg = one_line(e.what());
    const std::string first = argc > 1 ? argv[1] : "";
    bool known = false;
    for (const Command& c : starsim::cli::commands()) known = known || first == c.name;
    if (!first.empty() && first[0] != '-' && !known)
      msg = "unknown command '" + first + "' (commands: " + names + ")";  // e.g. "starsim rendr"
    std::cerr << "starsim: error: " << msg << " (starsim --help)\n";
    return 2;
  }

  starsim::io::set_recorded_command_line(starsim::io::result_changing_arguments(argc, argv));
  std::size_t k = 0;
  while (!*runs[k].first) ++k;
  const Command& command = starsim::cli::commands()[k];
  try {
    if (!threads_text.empty())
      common.threads = starsim::parse_thread_count(threads_text, "--threads " + threads_text);
  } catch (const starsim::InputError& e) {
    return error(e.what(), 2);
  }
  std::unique_ptr<tbb::global_control> limit;
  if (common.threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                  std::size_t(common.threads));
  starsim::cli::Console console = starsim::cli::terminal_console(quiet, verbose);
  common.console = &console;
  try {
    if (common.print_default) {
      std::cout << command.default_text();
      return 0;
    }
    if (command.out_required && common.out.empty())
      throw starsim::InputError(std::string(command.name) + ": --out FOLDER is required");
    common.overrides = common.override_args.parsed();
    // The scenario-key options, after --set (they win).
    for (const auto& o : starsim::scene::key_options()) {
      const auto& v = key_values[std::string(o.command) + " --" + o.name];
      if (v && o.command == std::string(command.name)) {
        common.overrides.push_back(starsim::scene::key_option_override(o, *v, std::string("--") + o.name + " " + *v));
        common.key_values[o.name] = *v;
      }
    }
    return runs[k].second(common);
  } catch (const starsim::InputError& e) {
    console.finish();
    return error(e.what(), 2);
  } catch (const starsim::OutputError& e) {
    console.finish();
    return error(e.what(), 1);
  } catch (const std::bad_alloc&) {
    console.finish();
    return error("out of memory", 1);
  } catch (const std::exception& e) {
    console.finish();
    std::cerr << "starsim: internal error: " << one_line(e.what()) << "\n";
    return 1;
  }
}
