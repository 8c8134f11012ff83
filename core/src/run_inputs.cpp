// The input files of the current run (run_inputs.h).
#include "starsim/core/run_inputs.h"

#include <sys/stat.h>

#include <mutex>
#include <vector>

#include "starsim/core/error.h"

namespace starsim {

namespace {

struct Input {
  dev_t dev;
  ino_t ino;
  std::string path;
};

std::mutex g_mutex;
std::vector<Input> g_inputs;

bool stat_of(const std::filesystem::path& p, struct stat& st) { return ::stat(p.c_str(), &st) == 0; }

}  // namespace

void note_input(const std::filesystem::path& path) noexcept {
  struct stat st{};
  if (!stat_of(path, st)) return;
  try {
    std::lock_guard<std::mutex> g(g_mutex);
    for (const auto& i : g_inputs)
      if (i.dev == st.st_dev && i.ino == st.st_ino) return;
    g_inputs.push_back({st.st_dev, st.st_ino, path.string()});
  } catch (...) {
  }
}

std::string input_at_or_under(const std::filesystem::path& target) {
  struct stat t{};
  if (!stat_of(target, t)) return "";
  std::lock_guard<std::mutex> g(g_mutex);
  for (const auto& i : g_inputs) {
    if (i.dev == t.st_dev && i.ino == t.st_ino) return i.path;
    if (!S_ISDIR(t.st_mode)) continue;
    // A folder holds the input if it is one of the input's real parents.
    std::error_code ec;
    const std::filesystem::path real = std::filesystem::canonical(i.path, ec);
    if (ec) continue;
    for (std::filesystem::path p = real.parent_path();; p = p.parent_path()) {
      struct stat s{};
      if (stat_of(p, s) && s.st_dev == t.st_dev && s.st_ino == t.st_ino) return i.path;
      if (p == p.root_path() || p.empty()) break;
    }
  }
  return "";
}

void refuse_input_as_output(const std::filesystem::path& target, const std::string& option) {
  const std::string input = input_at_or_under(target);
  if (input.empty()) return;
  std::error_code ec;
  const bool folder = std::filesystem::is_directory(target, ec);
  throw InputError(target.string() + ": " + option +
                   (folder ? " holds an input of this run (" + input + ")" : " names an input of this run") +
                   ": choose another path");
}

InputScope::InputScope() {
  std::lock_guard<std::mutex> g(g_mutex);
  g_inputs.clear();
}
InputScope::~InputScope() {
  std::lock_guard<std::mutex> g(g_mutex);
  g_inputs.clear();
}

}  // namespace starsim
