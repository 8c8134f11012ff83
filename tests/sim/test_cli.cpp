// The starsim command: successful runs write complete outputs; bad input
// exits with code 2, a one-line message and no files.
#include <catch2/catch.hpp>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "../scratch.h"
#include "starsim/io/exr.h"
#include "starsim/io/fits.h"
#include "starsim/io/png.h"
#include "starsim/io/truth.h"
#include "starsim/render/scene.h"
#include "starsim/scene/scenario.h"

namespace fs = std::filesystem;
using Catch::Matchers::Contains;

namespace {

struct Run {
  int rc = -1;
  std::string err;
};

fs::path scratch(const std::string& name) {
  const fs::path p = starsim::test::scratch_root("sim") / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

Run run(const std::string& args, const fs::path& dir) {
  const fs::path err = dir / "stderr.txt";
  const std::string cmd = std::string(STARSIM_CLI) + " " + args + " 2>" + err.string() + " >/dev/null";
  const int st = std::system(cmd.c_str());
  Run r;
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::ifstream in(err);
  std::ostringstream ss;
  ss << in.rdbuf();
  r.err = ss.str();
  return r;
}

void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

const std::string kGood = R"([scene]
exposure_s = 0.1
frames = 2
seed = 11
[camera]
width_px = 40
height_px = 30
fov_x_deg = 2
[detector]
read_noise_e = 5
background_e_per_px_s = 100
adc_bits = 10
full_well_e = 5000
[[star]]
x_px = 12.25
y_px = 9.5
electrons = 20000
[[star]]
x_px = 30
y_px = 20
electrons = 3000
)";

}  // namespace

TEST_CASE("render writes frames in all three formats, the truth table and the scenario", "[cli]") {
  const fs::path d = scratch("good");
  write(d / "s.toml", kGood);
  const Run r = run("render " + (d / "s.toml").string() + " --out " + (d / "out").string(), d);
  REQUIRE(r.rc == 0);
  for (const char* f : {"frame_0000.exr", "frame_0001.exr", "frame_0000.png", "frame_0001.png",
                        "frame_0000.fits", "frame_0001.fits", "truth.csv", "truth.json", "scenario.toml"})
    CHECK(fs::exists(d / "out" / f));
  // No hidden staging or temporary files are left behind.
  for (const auto& e : fs::directory_iterator(d / "out")) CHECK(e.path().filename().string()[0] != '.');
  // The three formats hold the same pixels, equal to an in-memory render.
  const auto exr = starsim::io::read_exr(d / "out" / "frame_0001.exr");
  const auto png = starsim::io::read_png(d / "out" / "frame_0001.png");
  const auto fits = starsim::io::read_fits(d / "out" / "frame_0001.fits");
  const starsim::render::Scene sc(starsim::scene::parse_scenario(kGood, "s.toml"));
  const auto mem = sc.render(1, 11);
  bool same = true;
  for (std::size_t i = 0; i < mem.size(); ++i)
    same = same && exr.image.data()[i] == mem.data()[i] && png.image.data()[i] == mem.data()[i] &&
           fits.image.data()[i] == mem.data()[i];
  CHECK(same);
  CHECK(fits.meta.adc_bits == 10);
  CHECK(*fits.meta.seed == 11);
  CHECK(exr.channel("electrons") != nullptr);
  // The truth table matches the scene.
  const auto truth = starsim::io::read_truth_csv(d / "out" / "truth.csv");
  REQUIRE(truth.size() == 4);
  CHECK(truth[0].x_px == 12.25);
  CHECK(truth[0].y_px == 9.5);
  CHECK(truth[3].frame == 1);
  CHECK(truth[3].flux_e == 3000);
}

TEST_CASE("render options --format --frames --seed override the scenario and --threads does not change pixels",
          "[cli]") {
  const fs::path d = scratch("opts");
  write(d / "s.toml", kGood);
  const std::string s = (d / "s.toml").string();
  REQUIRE(run("render " + s + " --format fits --frames 1 --seed 5 --threads 1 --out " + (d / "a").string(), d).rc == 0);
  REQUIRE(run("render " + s + " --format fits --frames 1 --seed 5 --threads 2 --out " + (d / "b").string(), d).rc == 0);
  CHECK_FALSE(fs::exists(d / "a" / "frame_0000.exr"));
  CHECK_FALSE(fs::exists(d / "a" / "frame_0001.fits"));
  const auto a = starsim::io::read_fits(d / "a" / "frame_0000.fits");
  const auto b = starsim::io::read_fits(d / "b" / "frame_0000.fits");
  CHECK(a.image.pixels().size() == b.image.pixels().size());
  CHECK(std::equal(a.image.pixels().begin(), a.image.pixels().end(), b.image.pixels().begin()));
  CHECK(*a.meta.seed == 5);
}

TEST_CASE("render without a scenario uses the embedded default", "[cli]") {
  const fs::path d = scratch("default");
  REQUIRE(run("render --format png --out " + (d / "out").string(), d).rc == 0);
  CHECK(fs::exists(d / "out" / "frame_0000.png"));
}

TEST_CASE("Bad input exits with code 2, a one-line message naming file and key, and writes nothing",
          "[cli][bad-input]") {
  struct Case {
    const char* name;
    std::string text;
    std::vector<std::string> expect;
  };
  const std::vector<Case> cases = {
      {"malformed", "[scene\nframes = 1\n", {"s.toml:1", "malformed TOML"}},
      {"unknown", kGood + "[render]\nmax_radius = 3\n", {"s.toml:", "'render.max_radius'", "did you mean 'max_radius_px'"}},
      {"type", "[scene]\nexposure_s = \"long\"\n", {"s.toml:2", "'scene.exposure_s'", "expected a number"}},
      {"sigma", kGood + "[psf]\nsigma_px = -0.5\n", {"'psf.sigma_px'"}},
      {"bits", "[camera]\nwidth_px = 8\nheight_px = 8\nfov_x_deg = 1\n[detector]\nadc_bits = 20\n", {"s.toml:6", "'detector.adc_bits'", "1..16"}},
      {"huge", "[camera]\nwidth_px = 60000\nheight_px = 60000\nfov_x_deg = 10\n", {"'camera.width_px'", "memory"}},
      {"fillfactor", "[camera]\nwidth_px = 8\nheight_px = 8\nfov_x_deg = 1\n[detector]\nfill_x = 1.2\n", {"'detector.fill_x'"}},
  };
  for (const auto& c : cases) {
    DYNAMIC_SECTION(c.name) {
      const fs::path d = scratch(std::string("bad_") + c.name);
      write(d / "s.toml", c.text);
      const Run r = run("render " + (d / "s.toml").string() + " --out " + (d / "out").string(), d);
      CHECK(r.rc == 2);
      CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
      for (const auto& e : c.expect) CHECK_THAT(r.err, Contains(e));
      CHECK_FALSE(fs::exists(d / "out"));
    }
  }
  SECTION("missing scenario file") {
    const fs::path d = scratch("bad_missing");
    const Run r = run("render " + (d / "nope.toml").string() + " --out " + (d / "out").string(), d);
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Contains("nope.toml") && Contains("does not exist"));
    CHECK_FALSE(fs::exists(d / "out"));
  }
  SECTION("unknown format and unknown option") {
    const fs::path d = scratch("bad_format");
    CHECK(run("render --format tiff --out " + (d / "out").string(), d).rc == 2);
    CHECK_FALSE(fs::exists(d / "out"));
    CHECK(run("render --bogus --out " + (d / "out").string(), d).rc == 2);
    CHECK_FALSE(fs::exists(d / "out"));
  }
}

TEST_CASE("The version and help options succeed", "[cli]") {
  const fs::path d = scratch("help");
  CHECK(run("--version", d).rc == 0);
  CHECK(run("--help", d).rc == 0);
}

TEST_CASE("The print-default option prints the embedded scenario of render and of microstep, which load as they are",
          "[cli]") {
  const fs::path d = scratch("print_default");
  for (const auto& [cmd, file] : {std::pair{"render", "scenarios/default.toml"},
                                  std::pair{"microstep", "scenarios/paper/hu2017.toml"}}) {
    const std::string cli = std::string(STARSIM_CLI) + " " + cmd + " --print-default > " + (d / "p.toml").string();
    REQUIRE(std::system(cli.c_str()) == 0);
    std::ifstream a(d / "p.toml"), b(fs::path(STARSIM_SOURCE_DIR) / file);
    std::stringstream sa, sb;
    sa << a.rdbuf();
    sb << b.rdbuf();
    CHECK(sa.str() == sb.str());
    CHECK(run(std::string(cmd) + " " + (d / "p.toml").string() + " --out " + (d / "out").string(), d).rc == 0);
    fs::remove_all(d / "out");
  }
}

TEST_CASE("microstep runs the embedded seed reproduction and compensate applies its model", "[cli][microstep]") {
  const fs::path d = scratch("microstep");
  const fs::path out = d / "out";
  REQUIRE(run("microstep --out " + out.string(), d).rc == 0);
  for (const char* f : {"report.md", "report.json", "table1.csv", "metrics.csv", "transfer.csv", "scenario.toml",
                        "models/correction_position.json"})
    CHECK(fs::exists(out / f));
  std::ifstream md(out / "report.md");
  std::stringstream ss;
  ss << md.rdbuf();
  CHECK_THAT(ss.str(), Contains("Table 1") && Contains("0.0419"));
  // One thread gives the same per-position numbers as all cores.
  REQUIRE(run("microstep --threads 1 --out " + (d / "out1").string(), d).rc == 0);
  auto slurp = [](const fs::path& p) {
    std::ifstream f(p);
    std::stringstream t;
    t << f.rdbuf();
    return t.str();
  };
  CHECK(slurp(out / "runs" / "centre_x.csv") == slurp(d / "out1" / "runs" / "centre_x.csv"));
  CHECK(slurp(out / "table1.csv") == slurp(d / "out1" / "table1.csv"));

  write(d / "centroids.csv", "id,x,y\n1,1023.3,1024.6\n2,10.75,20.25\n");
  const fs::path corrected = d / "corrected.csv";
  REQUIRE(run("compensate " + (out / "models" / "correction_position.json").string() + " " +
                  (d / "centroids.csv").string() + " --out " + corrected.string(),
              d).rc == 0);
  std::ifstream in(corrected);
  std::string header;
  std::getline(in, header);
  CHECK_THAT(header, Contains("id") && Contains("x_corrected") && Contains("y_corrected"));

  // Bad input: a missing model file, a CSV without a y column.
  Run r = run("compensate " + (d / "nope.json").string() + " " + (d / "centroids.csv").string(), d);
  CHECK(r.rc == 2);
  CHECK_THAT(r.err, Contains("nope.json"));
  write(d / "bad.csv", "x\n1.5\n");
  r = run("compensate " + (out / "models" / "correction_position.json").string() + " " + (d / "bad.csv").string(), d);
  CHECK(r.rc == 2);
  CHECK_THAT(r.err, Contains("bad.csv"));
  // A misspelt micro-step key: exit 2 and no report.
  write(d / "m.toml", "[camera]\nfov_x_deg = 18\n[microstep]\nelectrons = 1000\nstep_arcsek = 1\n[[microstep.run]]\nname = \"a\"\n");
  r = run("microstep " + (d / "m.toml").string() + " --out " + (d / "mout").string(), d);
  CHECK(r.rc == 2);
  CHECK_THAT(r.err, Contains("m.toml:5") && Contains("step_arcsek"));
  CHECK_FALSE(fs::exists(d / "mout"));
}

TEST_CASE("starsim sensors lists the built-in sensors and prints one's TOML, byte for byte", "[cli][sensor]") {
  const fs::path dir = scratch("sensors");
  auto out_of = [&](const std::string& args, int& rc) {
    const std::string cmd = std::string(STARSIM_CLI) + " sensors " + args + " >" + (dir / "out.txt").string() +
                            " 2>" + (dir / "err.txt").string();
    const int st = std::system(cmd.c_str());
    rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    std::ifstream in(dir / "out.txt");
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  int rc = -1;
  CHECK_THAT(out_of("", rc), Contains("builtin:hu2017  the seed's star sensor"));
  CHECK(rc == 0);
  std::ifstream file(fs::path(STARSIM_SOURCE_DIR) / "scenarios" / "sensors" / "hu2017.toml");
  std::ostringstream text;
  text << file.rdbuf();
  CHECK(out_of("builtin:hu2017", rc) == text.str());
  CHECK(rc == 0);
  const Run bad = run("sensors builtin:nope", dir);
  CHECK(bad.rc == 2);
  CHECK_THAT(bad.err, Contains("'builtin:nope' is not a built-in sensor (there is \"builtin:hu2017\")"));
}
