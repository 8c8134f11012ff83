// Plugin search paths (plugins.h) and the SVG renderer's front end (svg_raster.h).
#include "plugins.h"

#include <spawn.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include "starsim/core/error.h"
#include "starsim/core/limits.h"
#include "starsim/io/svg_raster.h"
#include "svg_protocol.h"

extern char** environ;

namespace fs = std::filesystem;

namespace starsim::io {

std::vector<fs::path> plugin_candidates(const PluginPaths& p) {
  std::vector<fs::path> c;
  if (const char* env = std::getenv(p.env); env && *env) c.emplace_back(env);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && p.from_bindir) c.push_back(exe.parent_path() / p.from_bindir);
  if (p.build) c.emplace_back(p.build);
  if (p.install) c.emplace_back(p.install);
  return c;
}

namespace {

// The renderer process starsim-svg (svg_renderer.cpp), started on the first
// plot and kept for the later ones; its stderr goes to a memory file, read
// only to explain its end.
class Renderer {
 public:
  // At exit the renderer reads end of input and exits by itself (not waited for).
  ~Renderer() {
    if (fd_ >= 0) ::close(fd_);
    if (err_ >= 0) ::close(err_);
  }

  std::vector<unsigned char> render(std::string_view svg, double scale) {
    if (pid_ <= 0) start();
    const std::uint64_t n = svg.size();
    std::uint8_t status = 0;
    std::uint64_t m = 0;
    if (!send_all(&n, sizeof n) || !send_all(&scale, sizeof scale) || !send_all(svg.data(), svg.size()) ||
        !recv_all(&status, 1) || !recv_all(&m, sizeof m) || m > (std::uint64_t(1) << 32))
      throw OutputError("plots: " + ended());
    std::vector<unsigned char> out(m);
    if (!recv_all(out.data(), out.size())) throw OutputError("plots: " + ended());
    if (status != 0) throw OutputError(std::string(out.begin(), out.end()));
    return out;
  }

 private:
  void start() {
    std::string why;
    for (const auto& p : plugin_candidates({"STARSIM_SVG_RENDERER", STARSIM_SVG_RENDERER_FROM_BINDIR,
                                            STARSIM_SVG_RENDERER_BUILD, STARSIM_SVG_RENDERER_INSTALL})) {
      std::error_code ec;
      if (!fs::is_regular_file(p, ec)) {
        why += (why.empty() ? "" : "; ") + p.string() + ": not there";
        continue;
      }
      const std::string e = spawn(p);
      if (e.empty()) return;
      why += (why.empty() ? "" : "; ") + p.string() + ": " + e;
    }
    throw OutputError("PNG plots need starsim's SVG renderer starsim-svg, which could not be started (" + why +
                      "): reinstall starsim, or set STARSIM_SVG_RENDERER to its path");
  }

  // Starts `exe`, reads its greeting; an error text, or "" with the renderer running.
  std::string spawn(const fs::path& exe) {
    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) return std::strerror(errno);
    err_ = ::memfd_create("starsim-svg-stderr", MFD_CLOEXEC);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, sv[1], 0);
    posix_spawn_file_actions_adddup2(&fa, sv[1], 1);
    if (err_ >= 0) posix_spawn_file_actions_adddup2(&fa, err_, 2);
    const std::string path = exe.string();
    char* argv[] = {const_cast<char*>(path.c_str()), const_cast<char*>(svg_protocol::kServe), nullptr};
    pid_t pid = 0;
    const int rc = ::posix_spawn(&pid, path.c_str(), &fa, nullptr, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    ::close(sv[1]);
    fd_ = sv[0];
    if (rc != 0) {
      stop();
      return std::strerror(rc);
    }
    pid_ = pid;
    exe_ = path;
    const std::string want = svg_protocol::greeting();
    std::string got(want.size(), '\0');
    if (!recv_all(got.data(), got.size())) {
      const std::string e = ended();
      return e;
    }
    if (got != want) {
      stop();
      return "from another starsim build";
    }
    return {};
  }

  bool send_all(const void* p, std::size_t n) {
    auto* c = static_cast<const char*>(p);
    while (n > 0) {
      const ssize_t k = ::send(fd_, c, n, MSG_NOSIGNAL);
      if (k < 0 && errno == EINTR) continue;
      if (k <= 0) return false;
      c += k, n -= std::size_t(k);
    }
    return true;
  }

  bool recv_all(void* p, std::size_t n) {
    auto* c = static_cast<char*>(p);
    while (n > 0) {
      const ssize_t k = ::recv(fd_, c, n, 0);
      if (k < 0 && errno == EINTR) continue;
      if (k <= 0) return false;
      c += k, n -= std::size_t(k);
    }
    return true;
  }

  // Why the renderer stopped answering (it is reaped here): its exit status
  // and the last line it wrote to stderr.
  std::string ended() {
    std::string last;
    if (err_ >= 0) {
      std::string text;
      char buf[4096];
      for (off_t off = 0;;) {
        const ssize_t k = ::pread(err_, buf, sizeof buf, off);
        if (k <= 0) break;
        text.append(buf, std::size_t(k)), off += k;
        if (text.size() > (1 << 20)) break;
      }
      std::size_t e = text.find_last_not_of(" \n\r\t");
      if (e != std::string::npos) {
        std::size_t b = text.rfind('\n', e);
        last = text.substr(b == std::string::npos ? 0 : b + 1, e - (b == std::string::npos ? 0 : b + 1) + 1);
      }
    }
    int st = 0;
    std::string how = "stopped answering";
    if (pid_ > 0) {
      if (fd_ >= 0) ::close(fd_), fd_ = -1;  // a renderer still alive reads end of input and exits
      pid_t r;
      do r = ::waitpid(pid_, &st, 0);
      while (r < 0 && errno == EINTR);
      if (r == pid_ && WIFSIGNALED(st))
        how = "was ended by signal " + std::to_string(WTERMSIG(st)) + " (" + ::strsignal(WTERMSIG(st)) + ")";
      else if (r == pid_ && WIFEXITED(st))
        how = "exited with status " + std::to_string(WEXITSTATUS(st));
      pid_ = -1;
    }
    const std::string exe = exe_;
    stop();
    std::string m = "the SVG renderer " + exe + " " + how;
    if (!last.empty()) m += ": " + last.substr(0, 300);
    if (memory_limit_bytes() > 0) m += " (it runs under this process's memory limit: raise the limit)";
    return m;
  }

  void stop() {
    if (fd_ >= 0) ::close(fd_), fd_ = -1;
    if (err_ >= 0) ::close(err_), err_ = -1;
    if (pid_ > 0) {
      int st = 0;
      while (::waitpid(pid_, &st, 0) < 0 && errno == EINTR) {
      }
      pid_ = -1;
    }
  }

  pid_t pid_ = -1;
  int fd_ = -1, err_ = -1;
  std::string exe_;
};

}  // namespace

std::vector<unsigned char> svg_to_png(std::string_view svg, double scale) {
  static std::mutex mutex;
  static Renderer renderer;
  std::lock_guard<std::mutex> lock(mutex);
  return renderer.render(svg, scale);
}

}  // namespace starsim::io
