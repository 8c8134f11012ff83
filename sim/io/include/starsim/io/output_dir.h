#pragma once
// Atomic output.
//
// Files: write_atomic() writes a file under a hidden temporary name next to
// its target and renames it into place only when it is complete; every byte
// goes through checked write(2) calls, so a full disk or a file-size limit
// is an OutputError naming the file (never a silently truncated file).
//
// Run folders: OutputDir stages a whole run in a hidden sibling folder
// ".NAME.starsim-staging-XXXXXX" next to the target and commit() puts it in
// place in one step: an atomic exchange of the two folders (renameat2
// RENAME_EXCHANGE), after which the previous run is deleted. At every
// moment the target holds exactly one complete run, the old one or the new
// one, never a mix. Rules:
//  - The target is locked for the object's lifetime (flock on the hidden
//    sibling ".NAME.starsim-lock"): a second run into the same folder is an
//    InputError "in use", and while the lock is held any staging folder left
//    by a killed run (SIGKILL) is deleted.
//  - A target that exists and is not empty must be a previous starsim run
//    (it holds starsim-run.json, the manifest commit() writes), unless
//    `force`; a symbolic link as the target is refused. Nothing inside the
//    old folder is opened or followed: it is renamed away and deleted
//    (symlinks in it are removed, not followed).
//  - Without commit() (an exception unwinds) the staging folder and the
//    lock are removed; parent folders this object created are removed again.
//  - abandon_all_outputs() does the same for every live OutputDir, for a
//    signal handler thread (SIGINT/SIGTERM): see interrupt.h.
// Protection is against errors, signals and kills of the process, not
// against power loss (no fsync).
//
// Errors: InputError for what the user chose (target is a file, in use, not
// a starsim run), OutputError for what the machine refused (permissions,
// disk full, file-size limit), both one line "path: reason".
#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "starsim/io/table.h"

namespace starsim::io {

// The manifest every committed run folder holds (file name).
inline constexpr const char* kRunManifest = "starsim-run.json";

// Calls write(tmp) with a hidden temporary path in target's folder, then
// renames tmp to target (replacing it). If write throws or the rename fails,
// tmp is removed and target is untouched. The folder must exist.
void write_atomic(const std::filesystem::path& target,
                  const std::function<void(const std::filesystem::path& tmp)>& write);

// write_atomic for a blob: every byte written and checked (OutputError on a
// short or failed write, naming `target`).
void write_text_atomic(const std::filesystem::path& target, std::string_view content);
void write_bytes_atomic(const std::filesystem::path& target, std::span<const unsigned char> bytes);

struct OutputOptions {
  bool force = false;   // replace a non-empty folder that is not a starsim run
  std::string command;  // recorded in the manifest, e.g. "render"
};

class OutputDir {
 public:
  explicit OutputDir(std::filesystem::path target, OutputOptions options = {});
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;
  ~OutputDir();

  const std::filesystem::path& target() const { return target_; }
  const std::filesystem::path& staging() const { return staging_; }

  // Where to write the file that will appear as target()/relative after
  // commit(). `relative` may contain sub-folders (created in staging) but no
  // "..", and must not be absolute (std::invalid_argument otherwise).
  std::filesystem::path path(std::string_view relative) const;
  // Writes `table` as CSV to path(relative), atomically; while a
  // TableCapture is open the table is also kept in memory, by `relative`.
  void write_table(std::string_view relative, const Table& table) const;

  // Writes the manifest and puts the staged run in place of the target
  // (see above). Callable once.
  void commit();
  bool committed() const { return committed_; }

  struct Live;  // registry entry for abandon_all_outputs() (output_dir.cpp)

 private:
  std::filesystem::path target_, staging_, lock_path_;
  std::vector<std::filesystem::path> made_parents_;  // created by us, deepest last
  OutputOptions options_;
  int lock_fd_ = -1;
  Live* live_ = nullptr;
  bool committed_ = false;
  void release() noexcept;
};

// The result tables of runs, in memory: while one is open, every table a run
// writes with OutputDir::write_table is also kept here, typed and with its
// units, by its path in the folder ("summary.csv", "runs/centre_x.csv").
// pystarsim.run returns them without reading CSV back. One at a time
// (std::logic_error otherwise); thread-safe (runs write from any thread).
class TableCapture {
 public:
  TableCapture();
  ~TableCapture();
  TableCapture(const TableCapture&) = delete;
  TableCapture& operator=(const TableCapture&) = delete;
  // The tables kept so far (the capture is left empty).
  std::map<std::string, Table> take();
};

// Removes the staging folders and locks of every live OutputDir (a run being
// interrupted); the objects must not be used afterwards. Thread-safe; used by
// the CLI's signal thread right before it exits.
void abandon_all_outputs() noexcept;

// The command line the manifest of every run this thread commits records
// ("command_line"), as the front end reports it: the arguments as given, less
// those that cannot change a result (--out DIR, --threads, -q, -v, --force,
// --resume), so reruns into other folders or with other thread counts still
// give identical folders. pystarsim records the equivalent command line.
void set_recorded_command_line(std::vector<std::string> args);
// args[1..] less the options above, after "starsim" (what the CLI records).
std::vector<std::string> result_changing_arguments(int argc, const char* const* argv);

// "." + target's name + suffix: the hidden siblings (staging folder, lock,
// temporaries, a sweep's checkpoints). A name too long to take the suffix
// within the 255 bytes of a file name is shortened to its head and a hash of
// all of it, so folders of any valid name can be used.
std::string hidden_sibling_name(const std::filesystem::path& target, std::string_view suffix);

// True if `folder` holds a committed starsim run (a readable manifest).
bool is_starsim_run(const std::filesystem::path& folder);

}  // namespace starsim::io
