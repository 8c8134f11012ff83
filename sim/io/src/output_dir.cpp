#include "starsim/io/output_dir.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "common.h"
#include "starsim/core/error.h"

namespace fs = std::filesystem;

namespace starsim::io {
namespace {

std::atomic<unsigned long> g_tmp_counter{0};

// Hidden sibling of `target` unique to this process and call.
fs::path temp_sibling(const fs::path& target) {
  const auto n = g_tmp_counter.fetch_add(1);
  std::string name = ".";
  name += target.filename().string();
  name += '.';
  name += std::to_string(::getpid());
  name += '-';
  name += std::to_string(n);
  name += ".tmp";
  return target.parent_path() / name;
}

[[noreturn]] void fail(const fs::path& p, const std::string& reason) { detail::fail(p, reason); }

}  // namespace

void write_atomic(const fs::path& target, const std::function<void(const fs::path&)>& write) {
  if (target.filename().empty()) fail(target, "not a file name");
  const fs::path dir = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) fail(target, "cannot write: folder '" + dir.string() + "' does not exist");
  if (fs::is_directory(target, ec)) fail(target, "cannot write: a folder of that name exists");
  const fs::path tmp = temp_sibling(target);
  try {
    write(tmp);
    if (!fs::exists(tmp, ec)) fail(target, "cannot write: the writer produced no file");
    fs::rename(tmp, target);
  } catch (const fs::filesystem_error& e) {
    fs::remove(tmp, ec);
    fail(target, std::string("cannot write: ") + e.code().message());
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
}

void write_text_atomic(const fs::path& target, std::string_view content) {
  write_atomic(target, [&](const fs::path& tmp) {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) fail(target, std::string("cannot write: ") + std::strerror(errno));
    f.write(content.data(), std::streamsize(content.size()));
    f.close();
    if (!f) fail(target, "cannot write: write error (disk full?)");
  });
}

OutputDir::OutputDir(fs::path target) : target_(std::move(target)) {
  if (target_.empty()) fail(".", "output folder name is empty");
  std::error_code ec;
  const auto st = fs::status(target_, ec);
  if (fs::exists(st)) {
    if (!fs::is_directory(st)) fail(target_, "cannot use as output folder: it is not a folder");
  } else {
    fs::create_directories(target_, ec);
    if (ec) fail(target_, "cannot create output folder: " + ec.message());
    created_target_ = true;
  }
  std::string templ = (target_ / ".starsim-staging-XXXXXX").string();
  if (::mkdtemp(templ.data()) == nullptr) {
    const std::string reason = std::strerror(errno);
    if (created_target_) fs::remove(target_, ec);
    fail(target_, "output folder is not writable: " + reason);
  }
  staging_ = templ;
}

OutputDir::~OutputDir() {
  std::error_code ec;
  if (!committed_) fs::remove_all(staging_, ec);
  if (created_target_ && fs::is_empty(target_, ec)) fs::remove(target_, ec);
}

fs::path OutputDir::path(std::string_view relative) const {
  const fs::path rel = fs::path(relative).lexically_normal();
  if (rel.empty() || rel.is_absolute() || rel.filename().empty())
    throw std::invalid_argument("OutputDir::path: '" + std::string(relative) + "' is not a relative file path");
  for (const auto& part : rel)
    if (part == "..") throw std::invalid_argument("OutputDir::path: '" + std::string(relative) + "' leaves the folder");
  const fs::path p = staging_ / rel;
  std::error_code ec;
  fs::create_directories(p.parent_path(), ec);
  if (ec) fail(target_ / rel, "cannot create folder: " + ec.message());
  return p;
}

void OutputDir::commit() {
  if (committed_) throw std::logic_error("OutputDir::commit called twice");
  // Files to move, collected before anything else is created in staging.
  std::vector<fs::path> files;
  for (auto it = fs::recursive_directory_iterator(staging_); it != fs::recursive_directory_iterator(); ++it)
    if (!it->is_directory()) files.push_back(fs::relative(it->path(), staging_));
  std::sort(files.begin(), files.end());

  const fs::path backup = staging_ / ".starsim-replaced";
  struct Move {
    fs::path rel;
    bool replaced = false;  // an existing target file was moved to backup
    bool moved = false;     // the staged file is now in the target
  };
  std::vector<Move> done;
  std::vector<fs::path> made_dirs;  // folders created in the target, in creation order
  fs::path current;
  try {
    for (const auto& rel : files) {
      current = target_ / rel;
      // Create missing parent folders of the destination, remembering them.
      std::vector<fs::path> missing;
      for (fs::path d = current.parent_path(); d != target_ && !fs::exists(d); d = d.parent_path())
        missing.push_back(d);
      for (auto d = missing.rbegin(); d != missing.rend(); ++d) {
        fs::create_directory(*d);
        made_dirs.push_back(*d);
      }
      Move m{rel};
      const auto st = fs::symlink_status(current);
      if (fs::is_directory(st)) fail(current, "cannot write: a folder of that name exists");
      done.push_back(m);
      if (fs::exists(st)) {
        fs::create_directories((backup / rel).parent_path());
        fs::rename(current, backup / rel);
        done.back().replaced = true;
      }
      fs::rename(staging_ / rel, current);
      done.back().moved = true;
    }
  } catch (const std::exception& e) {
    std::error_code ec;
    for (auto m = done.rbegin(); m != done.rend(); ++m) {
      if (m->moved) fs::rename(target_ / m->rel, staging_ / m->rel, ec);
      if (m->replaced) fs::rename(backup / m->rel, target_ / m->rel, ec);
    }
    for (auto d = made_dirs.rbegin(); d != made_dirs.rend(); ++d) fs::remove(*d, ec);
    if (dynamic_cast<const InputError*>(&e)) throw;
    const auto* fe = dynamic_cast<const fs::filesystem_error*>(&e);
    fail(current, "cannot move output into place: " + (fe ? fe->code().message() : std::string(e.what())));
  }
  std::error_code ec;
  fs::remove_all(staging_, ec);
  committed_ = true;
}

}  // namespace starsim::io
