#pragma once
// The starsim commands as a registry: each command is one `Command` row,
// registered from its own file (cmd_*.cpp) with a static `Registrar`. The
// row declares the common options the command takes (--out, --force,
// --print-default, --set/--unset; the scenario-key options of
// scene::key_options() come with its name), the help strings that differ,
// and `declare`, which adds the command's own options to its subcommand and
// returns what runs it. main.cpp builds the command line from the rows and
// checks what is common once ("--out FOLDER is required").
#include <CLI/CLI.hpp>

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "commands.h"
#include "starsim/scene/overrides.h"

namespace starsim::cli {

// The common options as parsed, and the console, handed to a command's run.
struct Common {
  std::string out;                          // --out
  bool force = false, print_default = false;
  OverrideArgs override_args;               // --unset/--set as given
  std::vector<scene::Override> overrides;   // parsed, then the scenario-key options (they win)
  std::map<std::string, std::string> key_values;  // the scenario-key options given: "format" -> "png"
  int threads = 0;                          // --threads (0 = all cores)
  Console* console = nullptr;
};

struct Command {
  enum Takes : unsigned { kOut = 1, kForce = 2, kPrintDefault = 4, kOverrides = 8 };
  const char* name;
  const char* help;
  int order;                 // place in `starsim --help`
  unsigned takes;
  bool out_required = false;
  const char* out_help = "output folder (replaced as a whole by the new run)";
  const char* force_help = "replace a non-empty --out folder that is not a starsim run";
  const char* print_default_help = nullptr;   // with kPrintDefault
  const std::string& (*default_text)() = nullptr;  // what --print-default prints
  // Adds the command's own options to `app`; returns its run, called after
  // parsing when the command was given (exit code; throws Input/OutputError).
  std::function<std::function<int(Common&)>(CLI::App& app)> declare;
};

// Every registered command, in `order`.
const std::vector<Command>& commands();

struct Registrar {
  explicit Registrar(Command c);
};

// The line the signal thread prints after "interrupted by SIG...: " (set
// before any work starts).
void set_interrupt_note(const char* note);
const char* interrupt_note();

// The --shard/--slurm options of sweep and regress.
void add_scale_options(CLI::App& app, ScaleOut& scale);

// Whether a run loads the image plugin (EXR frames) before its first memory
// check: `formats` given (--format), else the scenario's [output] formats,
// peeked at (an output.* override, or a file that does not parse, counts as
// yes: the real parse reports its errors).
bool writes_exr(const std::optional<std::string>& formats, const std::string& path, const std::string& embedded,
                const OverrideArgs& ov);

}  // namespace starsim::cli
