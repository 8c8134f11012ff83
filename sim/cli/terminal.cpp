// The console of the starsim commands (commands.h): warnings and notes on
// stderr, progress with rate and ETA when stderr is a terminal, results on
// stdout unless -q.
#include <unistd.h>

#include <chrono>
#include <iostream>
#include <memory>
#include <mutex>

#include "commands.h"

namespace starsim::cli {

namespace {

// Progress on stderr when it is a terminal: "frames 12/200 (6%) 3.1/s ETA 1:02".
class Terminal {
 public:
  Terminal(bool quiet, bool verbose) : quiet_(quiet), verbose_(verbose), tty_(::isatty(2) == 1) {}

  Monitor monitor(const std::string& command) {
    Monitor m;
    m.on_warning = [this](const std::string& line) { print("starsim: warning: " + line); };
    if (verbose_) m.on_note = [this, command](const std::string& line) { print("starsim " + command + ": " + line); };
    if (tty_ && !quiet_)
      m.on_progress = [this, command](std::string_view stage, std::uint64_t done, std::uint64_t total) {
        progress(command, stage, done, total);
      };
    return m;
  }

  void print(const std::string& line) {
    std::lock_guard<std::mutex> g(mutex_);
    clear_line();
    std::cerr << line << "\n";
  }
  void finish() {
    std::lock_guard<std::mutex> g(mutex_);
    clear_line();
  }
  bool quiet() const { return quiet_; }
  bool verbose() const { return verbose_; }

 private:
  void clear_line() {
    if (shown_) std::cerr << "\r\033[K" << std::flush;
    shown_ = false;
  }
  void progress(const std::string& command, std::string_view stage, std::uint64_t done, std::uint64_t total) {
    using clock = std::chrono::steady_clock;
    std::lock_guard<std::mutex> g(mutex_);
    const auto now = clock::now();
    if (done == 0 || stage != stage_) {
      stage_ = stage;
      start_ = now;
    }
    if (done != total && now - last_ < std::chrono::milliseconds(200)) return;
    last_ = now;
    const double t = std::chrono::duration<double>(now - start_).count();
    const std::string line = progress_line("starsim " + command, stage, done, total, t);
    std::cerr << "\r\033[K" << line << std::flush;
    shown_ = true;
  }

  bool quiet_, verbose_, tty_;
  std::mutex mutex_;
  bool shown_ = false;
  std::string stage_;
  std::chrono::steady_clock::time_point start_{}, last_{};
};

}  // namespace

Console terminal_console(bool quiet, bool verbose) {
  auto t = std::make_shared<Terminal>(quiet, verbose);
  Console c;
  c.monitor = [t](const std::string& command) { return t->monitor(command); };
  c.finish = [t] { t->finish(); };
  c.out = [quiet](const std::string& text) {
    if (!quiet) std::cout << text << std::flush;
  };
  c.verbose = verbose;
  return c;
}

}  // namespace starsim::cli
