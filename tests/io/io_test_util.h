#pragma once
#include <sstream>
// Shared helpers for the io tests.
#include <bit>
#include <catch2/catch.hpp>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "../scratch.h"
#include "starsim/core/error.h"
#include "starsim/core/image.h"
#include "starsim/io/frame.h"

namespace iotest {

namespace fs = std::filesystem;

// An empty scratch folder for one test case under the build tree.
inline fs::path fresh_dir(const std::string& name) {
  const fs::path d = starsim::test::scratch_root("io") / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// The message of the starsim::InputError thrown by f (the test fails if none is thrown).
template <class F>
std::string input_error(F&& f) {
  try {
    f();
  } catch (const starsim::InputError& e) {
    return e.what();
  }
  FAIL("expected starsim::InputError");
  return {};
}

// The whole content of a file.
inline std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// True if both images have the same size, origin and bit patterns.
inline bool bit_identical(const starsim::ImageF& a, const starsim::ImageF& b) {
  if (a.width() != b.width() || a.height() != b.height() || a.origin_x() != b.origin_x() ||
      a.origin_y() != b.origin_y())
    return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::bit_cast<std::uint32_t>(a.data()[i]) != std::bit_cast<std::uint32_t>(b.data()[i])) return false;
  return true;
}

// A non-square test pattern of integer DN in [0, max], distinct along x and y.
inline starsim::ImageF dn_pattern(int w, int h, int max) {
  starsim::ImageF img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img(x, y) = float((x * 37 + y * 1009 + x * y * 7) % (max + 1));
  img(0, 0) = 0.0f;
  img(w - 1, h - 1) = float(max);
  return img;
}

}  // namespace iotest

namespace Catch {
// Prints FrameMeta field by field so a failed comparison shows the difference.
template <>
struct StringMaker<starsim::io::FrameMeta> {
  static std::string convert(const starsim::io::FrameMeta& m) {
    auto opt = [](const auto& o) { return o ? ::Catch::Detail::stringify(*o) : std::string("absent"); };
    std::string s = "{exposure_s=" + opt(m.exposure_s) + " gain=" + opt(m.gain_e_per_dn) +
                    " read_noise=" + opt(m.read_noise_e) + " saturate=" + opt(m.saturate_dn) +
                    " adc_bits=" + std::to_string(m.adc_bits) + " bunit=" + m.bunit + " seed=" + opt(m.seed) +
                    " frame=" + opt(m.frame) + " date=" + m.date_utc + " scenario=" +
                    ::Catch::Detail::stringify(m.scenario) + " extras={";
    for (const auto& [k, v] : m.extras) s += k + "=" + v + ";";
    return s + "}}";
  }
};
}  // namespace Catch
