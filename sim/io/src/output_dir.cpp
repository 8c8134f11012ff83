#include "starsim/io/output_dir.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdint>
#include <cstring>
#include <list>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "common.h"
#include "starsim/core/error.h"
#include "starsim/core/run_inputs.h"

namespace fs = std::filesystem;

namespace starsim::io {
namespace {

std::atomic<unsigned long> g_tmp_counter{0};

// Hidden sibling of `target` unique to this process and call.
fs::path temp_sibling(const fs::path& target) {
  const auto n = g_tmp_counter.fetch_add(1);
  std::string suffix(1, '.');  // (appends, not "." + s: GCC 12 warns falsely on that)
  suffix += std::to_string(::getpid());
  suffix += '-';
  suffix += std::to_string(n);
  suffix += ".tmp";
  return target.parent_path() / hidden_sibling_name(target, suffix);
}

[[noreturn]] void fail_input(const fs::path& p, const std::string& reason) { detail::fail(p, reason); }

[[noreturn]] void fail_output(const fs::path& p, const std::string& reason) {
  throw OutputError(detail::shown_path(p).string() + ": " + reason);
}

}  // namespace

// Registry of live OutputDirs and write_atomic temporaries, for
// abandon_all_outputs(). An entry exists exactly while its lock is held.
struct OutputDir::Live {
  fs::path staging, lock;
};

namespace {

thread_local std::vector<std::string> t_command_line;  // set_recorded_command_line
std::mutex g_mutex;                  // guards the registry and every commit's folder exchange
std::list<OutputDir::Live> g_live;   // stable addresses
std::set<fs::path> g_temps;          // write_atomic temporaries being written

// The parent folder of a target ("." for a bare name).
fs::path parent_of(const fs::path& target) {
  return target.parent_path().empty() ? fs::path(".") : target.parent_path();
}

// Names of the hidden siblings of `target`.
std::string sibling(const fs::path& target, const char* what) {
  return hidden_sibling_name(target, std::string(".starsim-") + what);
}

// renameat2(RENAME_EXCHANGE) (Linux >= 3.15, glibc >= 2.28): swaps two existing paths atomically.
int exchange(const fs::path& a, const fs::path& b) {
  return ::renameat2(AT_FDCWD, a.c_str(), AT_FDCWD, b.c_str(), RENAME_EXCHANGE);
}

void remove_tree(const fs::path& p) noexcept {
  std::error_code ec;
  fs::remove_all(p, ec);  // does not follow symbolic links
}

// A folder is a committed starsim run if it holds a manifest that says so
// (read without following a symlink).
bool has_manifest(const fs::path& folder) {
  const fs::path m = folder / kRunManifest;
  const int fd = ::open(m.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
  if (fd < 0) return false;
  struct stat st{};
  std::string text;
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size < (64 << 20)) {
    text.resize(std::size_t(st.st_size));
    std::size_t n = 0;
    while (n < text.size()) {
      const ssize_t r = ::read(fd, text.data() + n, text.size() - n);
      if (r <= 0) break;
      n += std::size_t(r);
    }
    text.resize(n);
  }
  ::close(fd);
  try {
    const auto j = nlohmann::json::parse(text);
    return j.is_object() && j.contains("starsim_run");
  } catch (const nlohmann::json::exception&) {
    return false;
  }
}

}  // namespace

// ---- files ------------------------------------------------------------------

void write_atomic(const fs::path& target, const std::function<void(const fs::path&)>& write) {
  if (target.filename().empty()) fail_input(target, "not a file name");
  const fs::path dir = parent_of(target);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) fail_input(target, "cannot write: folder '" + dir.string() + "' does not exist");
  if (fs::is_directory(target, ec)) fail_input(target, "cannot write: a folder of that name exists");
  const fs::path tmp = temp_sibling(target);
  {
    std::lock_guard<std::mutex> g(g_mutex);  // an interrupt removes it
    g_temps.insert(tmp);
  }
  auto forget = [&] {
    std::lock_guard<std::mutex> g(g_mutex);
    g_temps.erase(tmp);
  };
  try {
    write(tmp);
    if (!fs::exists(tmp, ec)) fail_output(target, "cannot write: the writer produced no file");
    fs::rename(tmp, target);
    forget();
  } catch (const fs::filesystem_error& e) {
    fs::remove(tmp, ec);
    forget();
    fail_output(target, std::string("cannot write: ") + e.code().message());
  } catch (...) {
    fs::remove(tmp, ec);
    forget();
    throw;
  }
}

void write_bytes_atomic(const fs::path& target, std::span<const unsigned char> bytes) {
  write_atomic(target, [&](const fs::path& tmp) {
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0666);
    if (fd < 0) fail_output(target, std::string("cannot write: ") + std::strerror(errno));
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t r = ::write(fd, bytes.data() + done, bytes.size() - done);
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) {
        const std::string reason = r < 0 ? std::strerror(errno) : "no progress";
        ::close(fd);
        fail_output(target, "cannot write: " + reason + " after " + std::to_string(done) + " of " +
                                std::to_string(bytes.size()) + " bytes");
      }
      done += std::size_t(r);
    }
    if (::close(fd) != 0) fail_output(target, std::string("cannot write: ") + std::strerror(errno));
  });
}

void write_text_atomic(const fs::path& target, std::string_view content) {
  write_bytes_atomic(target, {reinterpret_cast<const unsigned char*>(content.data()), content.size()});
}

bool is_starsim_run(const fs::path& folder) { return has_manifest(folder); }

// ---- run folders ---------------------------------------------------------------

OutputDir::OutputDir(fs::path target, OutputOptions options) : target_(std::move(target)), options_(std::move(options)) {
  if (target_.empty()) fail_input(".", "output folder name is empty");
  target_ = target_.lexically_normal();
  if (target_.filename().empty()) target_ = target_.parent_path();  // "out/" -> "out"
  if (target_.filename() == "." || target_.filename() == ".." || target_.filename().empty())
    fail_input(target_, "give the output folder by name (not '.' or '..')");
  std::error_code ec;
  const auto st = fs::symlink_status(target_, ec);
  if (fs::is_symlink(st)) fail_input(target_, "the output folder is a symbolic link; give the folder it points to");
  if (fs::exists(st) && !fs::is_directory(st)) fail_input(target_, "cannot use as output folder: it is not a folder");
  refuse_input_as_output(target_, "--out");  // the inputs read so far; commit() checks all of them

  // Parent folders: created if missing (and removed again if the run fails).
  const fs::path parent = parent_of(target_);
  {
    std::vector<fs::path> missing;
    for (fs::path d = parent; !d.empty() && !fs::exists(fs::symlink_status(d, ec)); d = d.parent_path()) {
      missing.push_back(d);
      if (d == d.parent_path()) break;
    }
    for (auto d = missing.rbegin(); d != missing.rend(); ++d) {
      if (!fs::create_directory(*d, ec) && ec) {
        release();
        fail_output(*d, "cannot create output folder: " + ec.message());
      }
      made_parents_.push_back(*d);
    }
  }
  if (!fs::is_directory(parent, ec)) fail_input(parent, "not a folder: cannot hold the output folder");

  // Lock (see the header): retried if the file we locked was unlinked meanwhile.
  // The registry mutex is held from the lock file's creation to its
  // registration, so an interrupt either sees the lock registered or no file.
  lock_path_ = parent / sibling(target_, "lock");
  std::string lock_error;
  bool in_use = false;
  {
    std::lock_guard<std::mutex> g(g_mutex);
    while (true) {
      const int fd = ::open(lock_path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
      if (fd < 0) {
        lock_error = "cannot create the output lock " + lock_path_.string() + ": " + std::strerror(errno);
        break;
      }
      if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
        const int e = errno;
        ::close(fd);
        in_use = e == EWOULDBLOCK;
        lock_error = std::string("cannot lock the output folder: ") + std::strerror(e);
        break;
      }
      struct stat a{}, b{};
      if (::fstat(fd, &a) == 0 && ::stat(lock_path_.c_str(), &b) == 0 && a.st_dev == b.st_dev &&
          a.st_ino == b.st_ino) {
        lock_fd_ = fd;
        g_live.push_back({{}, lock_path_});
        live_ = &g_live.back();
        break;
      }
      ::close(fd);
    }
  }
  if (lock_fd_ < 0) {
    release();
    if (in_use) fail_input(target_, "output folder in use by another starsim run (lock " + lock_path_.string() + ")");
    fail_output(target_, lock_error);
  }

  // With the lock held, hidden siblings of the target are leftovers of a killed run.
  const std::string stale = sibling(target_, "staging-"), old = sibling(target_, "old-");
  for (const auto& e : fs::directory_iterator(parent, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(stale, 0) == 0 || n.rfind(old, 0) == 0) remove_tree(e.path());
  }

  if (fs::exists(st) && !fs::is_empty(target_, ec) && !options_.force && !has_manifest(target_)) {
    release();
    fail_input(target_, "is not empty and is not a starsim output folder (no " + std::string(kRunManifest) +
                            "); choose another folder or add --force to replace it");
  }

  std::string templ = (parent / (stale + "XXXXXX")).string();
  std::string reason;
  {
    std::lock_guard<std::mutex> g(g_mutex);  // created and registered as one step
    if (::mkdtemp(templ.data()) == nullptr) reason = std::strerror(errno);
    else live_->staging = staging_ = templ;
  }
  if (reason.empty()) detail::show_as(staging_, target_);
  if (!reason.empty()) {
    release();
    fail_output(target_, "output folder is not writable: " + reason);
  }
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::chmod(staging_.c_str(), 0777 & ~mask);  // mkdtemp makes 0700; a run folder is an ordinary folder
}

void OutputDir::release() noexcept {
  if (!staging_.empty()) detail::show_as(staging_, {});
  std::lock_guard<std::mutex> g(g_mutex);
  if (live_) {
    g_live.remove_if([this](const Live& l) { return &l == live_; });
    live_ = nullptr;
  }
  if (!committed_ && !staging_.empty()) remove_tree(staging_);
  if (lock_fd_ >= 0) {
    ::unlink(lock_path_.c_str());  // before unlocking: a waiter re-checks the inode
    ::close(lock_fd_);
    lock_fd_ = -1;
  }
  std::error_code ec;
  if (!committed_)
    for (auto d = made_parents_.rbegin(); d != made_parents_.rend(); ++d) fs::remove(*d, ec);  // only if empty
  made_parents_.clear();
}

OutputDir::~OutputDir() { release(); }

namespace {
std::mutex capture_mutex;
std::optional<std::map<std::string, Table>> capture;
}  // namespace

TableCapture::TableCapture() {
  const std::lock_guard<std::mutex> lock(capture_mutex);
  if (capture) throw std::logic_error("TableCapture: one is already open");
  capture.emplace();
}

TableCapture::~TableCapture() {
  const std::lock_guard<std::mutex> lock(capture_mutex);
  capture.reset();
}

std::map<std::string, Table> TableCapture::take() {
  const std::lock_guard<std::mutex> lock(capture_mutex);
  return std::exchange(*capture, {});
}

void OutputDir::write_table(std::string_view relative, const Table& table) const {
  write_text_atomic(path(relative), table.to_csv());
  const std::lock_guard<std::mutex> lock(capture_mutex);
  if (capture) (*capture)[fs::path(relative).lexically_normal().generic_string()] = table;
}

fs::path OutputDir::path(std::string_view relative) const {
  const fs::path rel = fs::path(relative).lexically_normal();
  if (rel.empty() || rel.is_absolute() || rel.filename().empty())
    throw std::invalid_argument("OutputDir::path: '" + std::string(relative) + "' is not a relative file path");
  for (const auto& part : rel)
    if (part == "..") throw std::invalid_argument("OutputDir::path: '" + std::string(relative) + "' leaves the folder");
  if (rel == fs::path(kRunManifest)) throw std::invalid_argument("OutputDir::path: the manifest is written by commit()");
  // Sub-folders are created inside the staging folder only: if an interrupt
  // has already removed it, this fails instead of creating it again.
  std::error_code ec;
  fs::path d = staging_;
  for (auto it = rel.begin(); std::next(it) != rel.end(); ++it) {
    d /= *it;
    if (!fs::create_directory(d, ec) && ec) fail_output(target_ / rel, "cannot create folder: " + ec.message());
  }
  return staging_ / rel;
}

void OutputDir::commit() {
  if (committed_) throw std::logic_error("OutputDir::commit called twice");
  refuse_input_as_output(target_, "--out");  // replacing the folder would delete an input of this run
  // Manifest: every file with its size, sorted; no clock, so reruns are identical.
  std::vector<std::pair<std::string, std::uintmax_t>> files;
  for (auto it = fs::recursive_directory_iterator(staging_); it != fs::recursive_directory_iterator(); ++it)
    if (it->is_regular_file()) files.emplace_back(fs::relative(it->path(), staging_).generic_string(), it->file_size());
  std::sort(files.begin(), files.end());
  nlohmann::ordered_json m;
  m["starsim_run"] = 1;
  m["creator"] = detail::creator();
  m["command"] = options_.command;
  if (!t_command_line.empty()) m["command_line"] = t_command_line;
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const auto& [name, bytes] : files) list.push_back({{"path", name}, {"bytes", bytes}});
  m["files"] = std::move(list);
  write_text_atomic(staging_ / kRunManifest, m.dump(1) + "\n");

  std::unique_lock<std::mutex> g(g_mutex);  // an interrupt waits until the exchange is done
  std::error_code ec;
  const bool exists = fs::exists(fs::symlink_status(target_, ec));
  if (!exists) {
    if (::rename(staging_.c_str(), target_.c_str()) != 0)
      fail_output(target_, std::string("cannot move the run into place: ") + std::strerror(errno));
  } else if (exchange(staging_, target_) != 0) {
    if (errno != EINVAL && errno != ENOSYS && errno != EXDEV)
      fail_output(target_, std::string("cannot move the run into place: ") + std::strerror(errno));
    // No atomic exchange on this filesystem: move the old run aside, then the new one in.
    const fs::path aside = parent_of(target_) / (sibling(target_, "old-") + std::to_string(::getpid()));
    if (::rename(target_.c_str(), aside.c_str()) != 0)
      fail_output(target_, std::string("cannot move the previous run aside: ") + std::strerror(errno));
    if (::rename(staging_.c_str(), target_.c_str()) != 0) {
      const std::string reason = std::strerror(errno);
      ::rename(aside.c_str(), target_.c_str());
      fail_output(target_, "cannot move the run into place: " + reason);
    }
    staging_ = aside;  // the old run, deleted below
  }
  committed_ = true;
  detail::show_as(staging_, {});
  // The staging path now holds the previous run (or nothing): delete it.
  live_->staging = staging_;
  g.unlock();
  remove_tree(staging_);
}

void abandon_all_outputs() noexcept {
  // Never unlocked: the caller exits right after, and no commit may start.
  g_mutex.lock();
  for (const fs::path& t : g_temps) ::unlink(t.c_str());
  for (const OutputDir::Live& l : g_live) {
    if (!l.staging.empty()) {
      // Rename first, so writers still running cannot create files under the old name.
      const fs::path trash = l.staging.string() + "-abandoned";
      const fs::path& victim = ::rename(l.staging.c_str(), trash.c_str()) == 0 ? trash : l.staging;
      for (int i = 0; i < 5; ++i) {
        remove_tree(victim);
        std::error_code ec;
        if (!fs::exists(victim, ec)) break;
      }
    }
    ::unlink(l.lock.c_str());
  }
}

std::string hidden_sibling_name(const fs::path& target, std::string_view suffix) {
  // A file name has at most 255 bytes (NAME_MAX); 32 are left for what a
  // caller appends (mkdtemp's XXXXXX, a process id).
  constexpr std::size_t kMax = 255 - 32;
  std::string name = target.filename().string();
  if (1 + name.size() + suffix.size() > kMax) {
    std::uint64_t h = 1469598103934665603ULL;  // FNV-1a 64 of the whole name: stable across processes
    for (unsigned char c : name) h = (h ^ c) * 1099511628211ULL;
    char hex[20];
    std::snprintf(hex, sizeof hex, "~%016llx", (unsigned long long)h);
    name = name.substr(0, kMax - 1 - suffix.size() - 17) + hex;
  }
  std::string out(1, '.');
  out += name;
  out += suffix;
  return out;
}

void set_recorded_command_line(std::vector<std::string> args) { t_command_line = std::move(args); }

std::vector<std::string> result_changing_arguments(int argc, const char* const* argv) {
  std::vector<std::string> out{"starsim"};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" || a == "--threads") {
      ++i;  // and its value
      continue;
    }
    if (a.rfind("--out=", 0) == 0 || a.rfind("--threads=", 0) == 0 || a == "-q" || a == "--quiet" || a == "-v" ||
        a == "--verbose" || a == "--force" || a == "--resume" || a == "-qv" || a == "-vq")
      continue;
    out.push_back(a);
  }
  return out;
}

}  // namespace starsim::io
