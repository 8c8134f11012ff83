// The progress line shared by the command line and the Python module.
#include "starsim/core/monitor.h"

#include <cstdio>

namespace starsim {

std::string progress_line(std::string_view who, std::string_view stage, std::uint64_t done, std::uint64_t total,
                          double seconds) {
  char buf[200];
  int n = std::snprintf(buf, sizeof buf, "%.*s: %.*s %llu/%llu (%.0f%%)", int(who.size()), who.data(),
                        int(stage.size()), stage.data(), (unsigned long long)done, (unsigned long long)total,
                        total ? 100.0 * double(done) / double(total) : 100.0);
  if (done > 0 && seconds > 0.2 && n > 0 && n < int(sizeof buf)) {
    const double rate = double(done) / seconds, eta = double(total - done) / rate;
    std::snprintf(buf + n, sizeof buf - std::size_t(n), ", %.3g/s, ETA %d:%02d", rate, int(eta) / 60, int(eta) % 60);
  }
  return buf;
}

}  // namespace starsim
