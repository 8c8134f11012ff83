#pragma once
// The input files of the current run (scenarios, sweep and study files,
// baselines, tables, catalogues, models, frames), recorded as they are read,
// so that no output of the run can replace one of them (README "Outputs
// never replace inputs"). Files are compared by device and inode, never by
// spelling: "./a.toml", "a.toml" and a hard link or symlink to it are one file.
//
// The record is per process (the command line is one run). A front end that
// runs several runs in one process (pystarsim) opens an InputScope per run.
#include <filesystem>
#include <string>

namespace starsim {

// Records `path` as an input of the current run (nothing if it cannot be stat'ed). Thread-safe.
void note_input(const std::filesystem::path& path) noexcept;

// The first recorded input that `target` is (an existing file) or holds at
// any depth (an existing folder), as the path it was read by; "" if none.
std::string input_at_or_under(const std::filesystem::path& target);

// Throws InputError "<target>: <option> names an input of this run (<input>):
// choose another path" if input_at_or_under(target) is not empty.
void refuse_input_as_output(const std::filesystem::path& target, const std::string& option);

// Clears the record for a new run on construction and again on destruction.
class InputScope {
 public:
  InputScope();
  ~InputScope();
  InputScope(const InputScope&) = delete;
  InputScope& operator=(const InputScope&) = delete;
};

}  // namespace starsim
