// Scratch folders for unit tests, one tree per test process.
//
// ctest runs every TEST_CASE as its own process, in parallel (-j): a folder
// shared by name between processes races (one process truncates a file that
// another is reading). Each process therefore works under
// BUILD/test_scratch/<prefix>/p<pid>, removed when the process exits (kept
// when STARSIM_KEEP_SCRATCH is set, to look at after a failure).
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <system_error>

namespace starsim::test {

class ScratchRoot {
 public:
  explicit ScratchRoot(const std::string& prefix) {
    std::string pid = "p";  // in steps: GCC 12's -Wrestrict misfires on "lit" + std::string
    pid += std::to_string(static_cast<long>(::getpid()));
    path_ = std::filesystem::path(STARSIM_BINARY_DIR) / "test_scratch" / prefix / pid;
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchRoot() {
    if (std::getenv("STARSIM_KEEP_SCRATCH") != nullptr) return;
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchRoot(const ScratchRoot&) = delete;
  ScratchRoot& operator=(const ScratchRoot&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// This process's scratch folder for `prefix` (created on first use).
inline std::filesystem::path scratch_root(const std::string& prefix) {
  // One root per prefix; the few prefixes a test binary uses live until exit.
  static std::map<std::string, std::unique_ptr<ScratchRoot>> roots;
  auto& r = roots[prefix];
  if (!r) r = std::make_unique<ScratchRoot>(prefix);
  return r->path();
}

}  // namespace starsim::test
