#pragma once
// Shared helpers of the starsim libFuzzer targets (tests/fuzz/README.md).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

namespace starsim_fuzz {

// An empty temporary folder, created on first use and removed at exit: the
// base_dir of fuzzed scenarios, so relative file keys (psf file = ...,
// frames_csv = ...) never reach the repository or the current folder.
inline const std::string& empty_base_dir() {
  static const std::string dir = [] {
    std::string tmpl = (std::filesystem::temp_directory_path() / "starsim-fuzz-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) {
      std::perror("starsim fuzz: mkdtemp");
      std::abort();
    }
    static std::string to_remove;
    to_remove = tmpl;
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(to_remove, ec);
    });
    return tmpl;
  }();
  return dir;
}

// STARSIM_FUZZ_VERBOSE=1: print why each input was rejected (or "accepted"),
// to triage seeds: STARSIM_FUZZ_VERBOSE=1 ./fuzz_scenario -runs=0 corpus/fuzz_scenario
inline bool verbose() {
  static const bool v = [] {
    const char* e = std::getenv("STARSIM_FUZZ_VERBOSE");
    return e && *e && *e != '0';
  }();
  return v;
}
inline void note(const char* what) {
  if (verbose()) std::fprintf(stderr, "starsim-fuzz: %s\n", what);
}

// A property the library promises does not hold: report and abort, so
// libFuzzer records the input as a crash.
[[noreturn]] inline void property_failed(const char* what, const std::string& detail) {
  std::fprintf(stderr, "==starsim-fuzz== PROPERTY VIOLATED: %s\n%s\n", what, detail.c_str());
  std::fflush(stderr);
  std::abort();
}

// Exceptions: every target catches only the exception types its reader
// documents. Anything else escapes LLVMFuzzerTestOneInput, std::terminate
// runs at the throw site (no handler), and libFuzzer reports a deadly signal
// whose stack trace shows where the exception was thrown; libstdc++ prints
// "terminate called after throwing an instance of 'TYPE'  what(): ...".

}  // namespace starsim_fuzz
