// Atomic writes and the OutputDir transaction.
#include <sys/resource.h>

#include <csignal>
#include <stdexcept>

#include "io_test_util.h"
#include "starsim/io/fits.h"
#include "starsim/io/output_dir.h"
#include "starsim/io/truth.h"

using namespace starsim;
using namespace starsim::io;
namespace fs = std::filesystem;
using iotest::input_error;
using Catch::Matchers::Contains;

namespace {

std::vector<std::string> tree(const fs::path& dir) {  // every entry, relative, sorted
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) out.push_back(fs::relative(e.path(), dir).string());
  std::sort(out.begin(), out.end());
  return out;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  return {std::istreambuf_iterator<char>(f), {}};
}

}  // namespace

TEST_CASE("write_atomic leaves neither the file nor a temporary when the writer throws") {
  const auto dir = iotest::fresh_dir("atomic_throw");
  CHECK_THROWS_AS(write_atomic(dir / "f.txt",
                               [](const fs::path& tmp) {
                                 std::ofstream(tmp) << "half";
                                 throw std::runtime_error("disk on fire");
                               }),
                  std::runtime_error);
  CHECK(fs::is_empty(dir));
}

TEST_CASE("write_atomic keeps the old file intact if rewriting it fails, and replaces it on success") {
  const auto dir = iotest::fresh_dir("atomic_replace");
  write_text_atomic(dir / "f.txt", "old");
  CHECK_THROWS(write_atomic(dir / "f.txt", [](const fs::path& tmp) {
    std::ofstream(tmp) << "new but broken";
    throw std::runtime_error("fail");
  }));
  CHECK(slurp(dir / "f.txt") == "old");
  write_text_atomic(dir / "f.txt", "new");
  CHECK(slurp(dir / "f.txt") == "new");
  CHECK(tree(dir) == std::vector<std::string>{"f.txt"});
}

TEST_CASE("write_atomic into a missing folder is an InputError naming the file") {
  const auto dir = iotest::fresh_dir("atomic_nofolder");
  CHECK_THAT(input_error([&] { write_text_atomic(dir / "absent" / "f.txt", "x"); }),
             Contains("absent/f.txt") && Contains("does not exist"));
}

TEST_CASE("OutputDir leaves nothing behind in an existing target when the run throws before commit") {
  const auto dir = iotest::fresh_dir("outdir_throw");
  try {
    OutputDir out(dir);
    write_text_atomic(out.path("truth.csv"), "a,b\n");
    write_fits(out.path("frames/f0.fits"), iotest::dn_pattern(4, 4, 255), [] {
      FrameMeta m;
      m.adc_bits = 8;
      return m;
    }());
    CHECK(fs::exists(out.path("frames/f0.fits")));
    throw std::runtime_error("renderer failed");
  } catch (const std::runtime_error&) {
  }
  CHECK(fs::is_empty(dir));
}

TEST_CASE("OutputDir removes a target folder it created when the run throws before commit") {
  const auto dir = iotest::fresh_dir("outdir_created") / "new" / "run";
  try {
    OutputDir out(dir);
    write_text_atomic(out.path("x.txt"), "x");
    throw std::runtime_error("bad input found late");
  } catch (const std::runtime_error&) {
  }
  CHECK_FALSE(fs::exists(dir));
}

// Entries of the folder holding `target` that belong to it (the target and its hidden siblings).
std::vector<std::string> siblings(const fs::path& target) {
  std::vector<std::string> out;
  const std::string name = target.filename().string();
  for (const auto& e : fs::directory_iterator(target.parent_path())) {
    const std::string n = e.path().filename().string();
    if (n == name || n.rfind("." + name + ".", 0) == 0) out.push_back(n);
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST_CASE("OutputDir commit replaces the previous run as a whole: no old file survives, no staging or lock remains") {
  const auto dir = iotest::fresh_dir("outdir_commit") / "run";
  {
    OutputDir out(dir, {false, "test"});
    write_text_atomic(out.path("truth.csv"), "old");
    write_text_atomic(out.path("frames/f_0.txt"), "0");
    write_text_atomic(out.path("frames/f_1.txt"), "1");
    CHECK_FALSE(fs::exists(dir));  // nothing in place before commit
    out.commit();
    CHECK(out.committed());
  }
  CHECK(tree(dir) == std::vector<std::string>{"frames", "frames/f_0.txt", "frames/f_1.txt", kRunManifest, "truth.csv"});
  CHECK(is_starsim_run(dir));
  {
    OutputDir out(dir, {false, "test"});
    write_text_atomic(out.path("truth.csv"), "new");
    write_text_atomic(out.path("frames/f_0.txt"), "0 new");
    // Before commit the old run is untouched.
    CHECK(slurp(dir / "truth.csv") == "old");
    out.commit();
  }
  // f_1 of the old run is gone: a run is never mixed with the previous one.
  CHECK(tree(dir) == std::vector<std::string>{"frames", "frames/f_0.txt", kRunManifest, "truth.csv"});
  CHECK(slurp(dir / "truth.csv") == "new");
  CHECK(siblings(dir) == std::vector<std::string>{"run"});
  const std::string manifest = slurp(dir / kRunManifest);
  CHECK_THAT(manifest, Contains("\"command\": \"test\"") && Contains("\"path\": \"frames/f_0.txt\"") &&
                           Contains("\"bytes\": 5"));
}

TEST_CASE("OutputDir refuses a non-empty folder that is not a starsim run unless forced") {
  const auto dir = iotest::fresh_dir("outdir_foreign");
  write_text_atomic(dir / "thesis.tex", "precious");
  CHECK_THAT(input_error([&] { OutputDir out(dir); }),
             Contains("outdir_foreign") && Contains("not a starsim output folder") && Contains("--force"));
  CHECK(slurp(dir / "thesis.tex") == "precious");
  CHECK(siblings(dir) == std::vector<std::string>{"outdir_foreign"});
  {
    OutputDir out(dir, {true, "test"});
    write_text_atomic(out.path("a.txt"), "a");
    out.commit();
  }
  CHECK(tree(dir) == std::vector<std::string>{"a.txt", kRunManifest});
  // An empty folder is fine without force.
  const auto empty = iotest::fresh_dir("outdir_empty");
  OutputDir out(empty);
  out.commit();
  CHECK(is_starsim_run(empty));
}

TEST_CASE("A second OutputDir on a folder in use is an InputError, and the lock goes with the first") {
  const auto dir = iotest::fresh_dir("outdir_lock") / "run";
  {
    OutputDir first(dir);
    CHECK_THAT(input_error([&] { OutputDir second(dir); }), Contains("run") && Contains("in use"));
    CHECK(fs::exists(first.staging()));  // the refused second run removed nothing of the first
  }
  {
    OutputDir third(dir);
    third.commit();
  }
  CHECK(siblings(dir) == std::vector<std::string>{"run"});
}

TEST_CASE("Staging folders left by a killed run are removed by the next run into the same folder") {
  const auto dir = iotest::fresh_dir("outdir_stale") / "run";
  fs::create_directories(dir.parent_path() / ".run.starsim-staging-dead01" / "frames");
  write_text_atomic(dir.parent_path() / ".run.starsim-staging-dead01" / "frames" / "f.txt", "half");
  write_text_atomic(dir.parent_path() / ".run.starsim-lock", "");  // a SIGKILLed run leaves its (unlocked) lock file
  write_text_atomic(dir.parent_path() / ".other.starsim-staging-live01", "not ours");
  {
    OutputDir out(dir);
    out.commit();
  }
  CHECK(siblings(dir) == std::vector<std::string>{"run"});
  CHECK(fs::exists(dir.parent_path() / ".other.starsim-staging-live01"));
}

TEST_CASE("Replacing a run never follows a symbolic link out of the folder") {
  const auto base = iotest::fresh_dir("outdir_symlink");
  const auto victim = base / "victim";
  fs::create_directories(victim);
  write_text_atomic(victim / "data.txt", "keep me");
  const auto dir = base / "run";
  {
    OutputDir out(dir);
    write_text_atomic(out.path("a.txt"), "a");
    out.commit();
  }
  fs::create_directory_symlink(victim, dir / "frames");  // planted inside the run folder
  fs::create_symlink(victim / "data.txt", dir / "truth.csv");
  {
    OutputDir out(dir);
    write_text_atomic(out.path("truth.csv"), "new truth");
    write_text_atomic(out.path("frames/f.txt"), "new frame");
    out.commit();
  }
  CHECK(slurp(victim / "data.txt") == "keep me");
  CHECK(tree(victim) == std::vector<std::string>{"data.txt"});
  CHECK_FALSE(fs::is_symlink(dir / "truth.csv"));
  // The output folder itself may not be a symbolic link.
  fs::create_directory_symlink(victim, base / "link");
  CHECK_THAT(input_error([&] { OutputDir out(base / "link"); }), Contains("symbolic link"));
}

TEST_CASE("A write that hits the file-size limit is an OutputError naming the file, and leaves nothing") {
  const auto dir = iotest::fresh_dir("outdir_fsize");
  rlimit old{};
  REQUIRE(getrlimit(RLIMIT_FSIZE, &old) == 0);
  const auto prev = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 4096;
  REQUIRE(setrlimit(RLIMIT_FSIZE, &small) == 0);
  std::string text, fits_msg, png_msg;
  try {
    write_text_atomic(dir / "big.txt", std::string(10000, 'x'));
  } catch (const OutputError& e) {
    text = e.what();
  }
  FrameMeta m;
  m.adc_bits = 16;
  try {
    write_fits(dir / "big.fits", iotest::dn_pattern(64, 64, 60000), m);
  } catch (const OutputError& e) {
    fits_msg = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, prev);
  CHECK_THAT(text, Contains("big.txt") && Contains("File too large"));
  CHECK_THAT(fits_msg, Contains("big.fits") && Contains("File too large"));
  CHECK(fs::is_empty(dir));
}

TEST_CASE("OutputDir on an unusable folder is an InputError naming it") {
  const auto dir = iotest::fresh_dir("outdir_unusable");
  write_text_atomic(dir / "plain_file", "x");
  CHECK_THAT(input_error([&] { OutputDir out(dir / "plain_file"); }), Contains("plain_file") && Contains("not a folder"));
  CHECK_THAT(input_error([&] { OutputDir out(dir / "plain_file" / "sub"); }),
             Contains("plain_file") && Contains("not a folder"));
}

TEST_CASE("OutputDir::path refuses paths that leave the folder") {
  const auto dir = iotest::fresh_dir("outdir_paths");
  OutputDir out(dir);
  CHECK_THROWS_AS(out.path("../escape.txt"), std::invalid_argument);
  CHECK_THROWS_AS(out.path("/abs.txt"), std::invalid_argument);
  CHECK_THROWS_AS(out.path(""), std::invalid_argument);
  CHECK(out.path("a/../b.txt") == out.staging() / "b.txt");
}
