#include "starsim/core/limits.h"

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "starsim/core/error.h"
#include "starsim/core/memory_hook.h"
#include "starsim/core/parallel.h"

namespace starsim {
namespace {

// A number from a cgroup file ("max" = no limit).
double cgroup_value(const std::string& file) {
  std::ifstream in(file);
  std::string s;
  if (!(in >> s) || s == "max") return 0;
  try {
    const double v = std::stod(s);
    return v > 0 && v < 1e18 ? v : 0;  // v1 reports ~2^63 for "unlimited"
  } catch (...) {
    return 0;
  }
}

// What a cgroup still allows this process: min over this cgroup and its
// ancestors of (limit - usage); v2 memory.max / memory.current, else v1
// memory.limit_in_bytes / memory.usage_in_bytes. 0 if no limit is set.
double cgroup_available() {
  std::ifstream in("/proc/self/cgroup");
  std::string line;
  double best = 0;
  auto take = [&](const std::string& dir, const char* limit_file, const char* usage_file) {
    const double limit = cgroup_value(dir + "/" + limit_file);
    if (limit <= 0) return;
    const double avail = std::max(0.0, limit - cgroup_value(dir + "/" + usage_file));
    best = best > 0 ? std::min(best, avail) : std::max(avail, 1.0);
  };
  while (std::getline(in, line)) {
    // "0::/path" (v2) or "N:memory:/path" (v1)
    const auto a = line.find(':'), b = line.find(':', a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    const std::string ctrl = line.substr(a + 1, b - a - 1), path = line.substr(b + 1);
    if (ctrl.empty()) {
      for (std::string p = path;;) {  // a parent's limit applies too
        for (const char* root : {"/sys/fs/cgroup", "/sys/fs/cgroup/unified"})
          take(root + (p == "/" ? std::string() : p), "memory.max", "memory.current");
        if (p.empty() || p == "/") break;
        const auto k = p.rfind('/');
        p = k == 0 || k == std::string::npos ? "/" : p.substr(0, k);
      }
    } else if (ctrl.find("memory") != std::string::npos) {
      take("/sys/fs/cgroup/memory" + path, "memory.limit_in_bytes", "memory.usage_in_bytes");
      take("/sys/fs/cgroup/memory", "memory.limit_in_bytes", "memory.usage_in_bytes");
    }
  }
  return best;
}

// Virtual size of this process (the address-space limit counts it all).
double virtual_size() {
  std::ifstream in("/proc/self/statm");
  double pages = 0;
  in >> pages;
  return pages * double(sysconf(_SC_PAGE_SIZE));
}

struct Limit {
  double bytes = 0;
  const char* name = "physical memory";
};

std::atomic<void (*)()> g_before_check{nullptr};  // memory_hook.h
std::once_flag g_before_once;

// The memory this process may still allocate: the smallest of RAM, what the
// address-space / data rlimits leave above its current virtual size, and what
// its cgroup leaves.
Limit memory_limit() {
  if (void (*hook)() = g_before_check.load()) std::call_once(g_before_once, hook);
  Limit l;
  const double phys = double(sysconf(_SC_PHYS_PAGES)) * double(sysconf(_SC_PAGE_SIZE));
  if (phys > 0) l = {phys, "physical memory"};
  auto take = [&](double v, const char* name) {
    if (v > 0 && (l.bytes == 0 || v < l.bytes)) l = {v, name};
  };
  for (const auto& [res, name] : {std::pair{RLIMIT_AS, "address-space limit (ulimit -v)"},
                                  std::pair{RLIMIT_DATA, "data-segment limit (ulimit -d)"}}) {
    rlimit r{};
    if (getrlimit(res, &r) == 0 && r.rlim_cur != RLIM_INFINITY)
      take(std::max(1.0, double(r.rlim_cur) - virtual_size()), name);
  }
  take(cgroup_available(), "cgroup memory limit");
  return l;
}

std::string gb(double bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, bytes < 1e8 ? "%.3g" : "%.1f", bytes / 1e9);
  return buf;
}

[[noreturn]] void fail(const std::filesystem::path& p, std::string_view what, const std::string& reason) {
  throw InputError(p.string() + ": cannot read " + std::string(what) + ": " + reason);
}

const char* kind_of(mode_t m) {
  if (S_ISDIR(m)) return "it is a folder, not a file";
  if (S_ISFIFO(m)) return "it is a FIFO (named pipe), not a regular file";
  if (S_ISCHR(m) || S_ISBLK(m)) return "it is a device, not a regular file";
  if (S_ISSOCK(m)) return "it is a socket, not a regular file";
  return "it is not a regular file";
}

}  // namespace

void set_before_memory_check(void (*hook)()) { g_before_check.store(hook); }

double memory_limit_bytes() { return memory_limit().bytes; }

std::string memory_excess(double bytes, const std::string& what, double fraction) {
  const Limit l = memory_limit();
  if (l.bytes > 0 && !(bytes <= fraction * l.bytes)) {
    std::ostringstream os;
    os << what << " needs about " << gb(bytes) << " GB, more than ";
    if (fraction != 1.0) os << int(std::lround(fraction * 100)) << "% of ";
    os << "the " << gb(l.bytes) << " GB this process may still use (" << l.name << ")";
    return os.str();
  }
  return {};
}

void check_memory(double bytes, const std::string& where, const std::string& what, double fraction) {
  if (const std::string m = memory_excess(bytes, what, fraction); !m.empty()) throw InputError(where + ": " + m);
}

void require_regular_file(const std::filesystem::path& path, std::string_view what) {
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0)
    fail(path, what, errno == ENOENT ? "file does not exist" : std::strerror(errno));
  if (!S_ISREG(st.st_mode)) fail(path, what, kind_of(st.st_mode));
}

void check_json_nesting(std::string_view text, const std::string& where) {
  std::size_t depth = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth)
        throw InputError(where + ": JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
}

std::string read_text_file(const std::filesystem::path& path, std::size_t max_bytes, std::string_view what) {
  require_regular_file(path, what);
  // O_NONBLOCK: if the path was swapped for a FIFO after stat(), open() does not wait.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) fail(path, what, std::strerror(errno));
  struct stat st{};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    fail(path, what, "it is not a regular file");
  }
  auto too_large = [&] {
    ::close(fd);
    fail(path, what,
         "larger than the " + std::to_string(max_bytes >> 20) + " MiB this kind of input may have");
  };
  if (std::uint64_t(st.st_size) > max_bytes) too_large();
  std::string out;
  out.resize(std::size_t(st.st_size));
  std::size_t n = 0;
  while (true) {  // read to the end (the size may change; never beyond the cap)
    if (n == out.size()) {
      if (out.size() > max_bytes) too_large();
      out.resize(std::min<std::size_t>(std::max<std::size_t>(2 * out.size(), 4096), max_bytes + 1));
    }
    const ssize_t r = ::read(fd, out.data() + n, out.size() - n);
    if (r < 0) {
      if (errno == EINTR) continue;
      const std::string reason = std::strerror(errno);
      ::close(fd);
      fail(path, what, reason);
    }
    if (r == 0) break;
    n += std::size_t(r);
  }
  ::close(fd);
  if (n > max_bytes) too_large();
  out.resize(n);
  return out;
}

int parse_thread_count(const std::string& text, const std::string& label) {
  std::size_t used = 0;
  long long n = -1;
  try {
    if (!text.empty() && text.find_first_not_of("0123456789") == std::string::npos && text.size() <= 6)
      n = std::stoll(text, &used);
  } catch (...) {
  }
  if (used != text.size() || n < 0 || n > 1024)
    throw InputError(label + ": must be an integer in 0..1024 (0 = all cores)");
  return int(n);
}

}  // namespace starsim
