// Atomic writes and the OutputDir transaction.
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

TEST_CASE("OutputDir commit puts every file in place (sub-folders too), replaces old files, leaves no staging") {
  const auto dir = iotest::fresh_dir("outdir_commit");
  write_text_atomic(dir / "truth.csv", "old");
  write_text_atomic(dir / "keep.txt", "unrelated");
  {
    OutputDir out(dir);
    write_text_atomic(out.path("truth.csv"), "new");
    write_text_atomic(out.path("frames/f_0.txt"), "0");
    write_text_atomic(out.path("frames/f_1.txt"), "1");
    // Before commit: only the old files and the hidden staging folder.
    CHECK(std::distance(fs::directory_iterator(dir), fs::directory_iterator()) == 3);
    out.commit();
    CHECK(out.committed());
  }
  CHECK(tree(dir) == std::vector<std::string>{"frames", "frames/f_0.txt", "frames/f_1.txt", "keep.txt", "truth.csv"});
  CHECK(slurp(dir / "truth.csv") == "new");
  CHECK(slurp(dir / "keep.txt") == "unrelated");
}

TEST_CASE("OutputDir commit that fails midway undoes its moves and restores replaced files") {
  const auto dir = iotest::fresh_dir("outdir_rollback");
  write_text_atomic(dir / "a.txt", "old a");
  fs::create_directories(dir / "b.txt" / "inner");  // a folder where a file must go: the move fails
  {
    OutputDir out(dir);
    write_text_atomic(out.path("a.txt"), "new a");
    write_text_atomic(out.path("b.txt"), "new b");
    write_text_atomic(out.path("c/d.txt"), "new d");
    CHECK_THAT(input_error([&] { out.commit(); }), Contains("b.txt") && Contains("folder"));
    CHECK_FALSE(out.committed());
  }
  CHECK(tree(dir) == std::vector<std::string>{"a.txt", "b.txt", "b.txt/inner"});
  CHECK(slurp(dir / "a.txt") == "old a");
}

TEST_CASE("OutputDir on an unusable folder is an InputError naming it") {
  const auto dir = iotest::fresh_dir("outdir_unusable");
  write_text_atomic(dir / "plain_file", "x");
  CHECK_THAT(input_error([&] { OutputDir out(dir / "plain_file"); }), Contains("plain_file") && Contains("not a folder"));
  CHECK_THAT(input_error([&] { OutputDir out(dir / "plain_file" / "sub"); }),
             Contains("plain_file/sub") && Contains("cannot create output folder"));
}

TEST_CASE("OutputDir::path refuses paths that leave the folder") {
  const auto dir = iotest::fresh_dir("outdir_paths");
  OutputDir out(dir);
  CHECK_THROWS_AS(out.path("../escape.txt"), std::invalid_argument);
  CHECK_THROWS_AS(out.path("/abs.txt"), std::invalid_argument);
  CHECK_THROWS_AS(out.path(""), std::invalid_argument);
  CHECK(out.path("a/../b.txt") == out.staging() / "b.txt");
}
