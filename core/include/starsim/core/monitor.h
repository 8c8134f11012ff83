#pragma once
// Monitor: how a long-running driver reports to whoever runs it, without
// knowing whether that is a terminal, a log or a test. Both callbacks are
// optional; progress() may be called from several threads at once.
//
//   warning(line)              one line (no "starsim: warning:" prefix): input
//                              that was accepted but is not rendered as asked
//   progress(stage, done, total)  `done` of `total` work items of `stage`
//                              ("frames", "positions") are finished
//   note(line)                 verbose information (timings): never written
//                              into result files, so results stay reproducible
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

namespace starsim {

struct Monitor {
  std::function<void(const std::string& line)> on_warning;
  std::function<void(std::string_view stage, std::uint64_t done, std::uint64_t total)> on_progress;
  std::function<void(const std::string& line)> on_note;

  void warning(const std::string& line) const {
    if (on_warning) on_warning(line);
  }
  void note(const std::string& line) const {
    if (on_note) on_note(line);
  }
  void progress(std::string_view stage, std::uint64_t done, std::uint64_t total) const {
    if (on_progress) on_progress(stage, done, total);
  }
};

// "WHO: STAGE 12/200 (6%), 3.1/s, ETA 1:02" (rate and ETA once `seconds`
// since the stage began exceed 0.2 s): the progress line of a terminal.
std::string progress_line(std::string_view who, std::string_view stage, std::uint64_t done, std::uint64_t total,
                          double seconds);

}  // namespace starsim
