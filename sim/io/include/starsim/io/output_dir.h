#pragma once
// Atomic output. Every file starsim writes goes to a hidden temporary name in
// the destination folder and is renamed into place only when complete, so a
// reader never sees a half-written file. OutputDir extends this to a whole
// run: files are written into a hidden staging folder inside the target and
// moved into place by commit(); without commit() (an exception unwinds) the
// staging folder is deleted and the target holds no output of the run.
// Protection is against errors and crashes of the process (a killed process
// leaves at most a hidden ".starsim-*" folder or ".*.tmp" file), not against
// power loss (no fsync).
//
// All failures are starsim::InputError with a one-line "path: reason" message.
#include <filesystem>
#include <functional>
#include <string_view>

namespace starsim::io {

// Calls write(tmp) with a hidden temporary path in target's folder, then
// renames tmp to target (replacing it). If write throws or the rename fails,
// tmp is removed and target is untouched. The folder must exist.
void write_atomic(const std::filesystem::path& target,
                  const std::function<void(const std::filesystem::path& tmp)>& write);

// write_atomic for a text/binary blob.
void write_text_atomic(const std::filesystem::path& target, std::string_view content);

class OutputDir {
 public:
  // Creates `target` (and parents) if missing and a hidden staging folder in it.
  explicit OutputDir(std::filesystem::path target);
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;
  // Without commit(): removes the staging folder, and the target folder too
  // if this object created it and it is empty.
  ~OutputDir();

  const std::filesystem::path& target() const { return target_; }
  const std::filesystem::path& staging() const { return staging_; }

  // Where to write the file that will appear as target()/relative after
  // commit(). `relative` may contain sub-folders (created in staging) but no
  // "..", and must not be absolute (std::invalid_argument otherwise).
  std::filesystem::path path(std::string_view relative) const;

  // Moves every file of the staging folder to the same relative place in the
  // target (replacing existing files) and removes the staging folder. If a
  // move fails, the moves already made are undone (replaced files restored)
  // before the InputError propagates. Callable once.
  void commit();
  bool committed() const { return committed_; }

 private:
  std::filesystem::path target_, staging_;
  bool created_target_ = false;
  bool committed_ = false;
};

}  // namespace starsim::io
