#include "starsim/io/frames.h"

#include <algorithm>
#include <cctype>
#include <stdexcept>

#include "common.h"
#include "starsim/core/error.h"
#include "starsim/core/run_inputs.h"
#include "starsim/io/exr.h"
#include "starsim/io/fits.h"
#include "starsim/io/png.h"

namespace fs = std::filesystem;

namespace starsim::io {
namespace {

constexpr const char* kKnown = ".fits .fit .fts .fz .png .tif .tiff .exr";

bool lookup(const fs::path& p, FrameFormat& out) {
  const std::string e = detail::lower_extension(p);
  if (e == ".fits" || e == ".fit" || e == ".fts" || e == ".fz") out = FrameFormat::Fits;
  else if (e == ".png") out = FrameFormat::Png;
  else if (e == ".tif" || e == ".tiff") out = FrameFormat::Tiff;
  else if (e == ".exr") out = FrameFormat::Exr;
  else return false;
  return true;
}

}  // namespace

FrameFormat frame_format(const fs::path& path) {
  FrameFormat f{};
  if (!lookup(path, f))
    detail::fail(path, "unknown frame file extension '" + path.extension().string() + "' (known: " + kKnown + ")");
  return f;
}

bool is_frame_file(const fs::path& path) {
  FrameFormat f{};
  return lookup(path, f);
}

FrameFile read_frame_file(const fs::path& path) {
  note_input(path);
  switch (frame_format(path)) {
    case FrameFormat::Fits: return read_fits(path);
    case FrameFormat::Png: return read_png(path);
    case FrameFormat::Exr: return read_exr(path);
    case FrameFormat::Tiff: break;
  }
  return read_with_oiio(path);
}

ImageF read_frame(const fs::path& path) { return std::move(read_frame_file(path).image); }

void write_frame(const fs::path& path, const ImageF& image, const FrameMeta& meta, std::span<const Channel> extra) {
  const FrameFormat f = frame_format(path);
  if (f == FrameFormat::Exr) return write_exr(path, image, meta, extra);
  if (!extra.empty()) throw std::invalid_argument("write_frame: extra channels need EXR, not " + path.string());
  switch (f) {
    case FrameFormat::Fits: return write_fits(path, image, meta);
    case FrameFormat::Png: return write_png(path, image, meta);
    default: detail::fail(path, "cannot write: TIFF output is not offered (use .exr, .png or .fits)");
  }
}

const std::vector<FrameWriter>& frame_writers() {
  static const std::vector<FrameWriter> w{{"exr", ".exr", true, true}, {"png", ".png", false, false},
                                          {"fits", ".fits", false, false}};
  return w;
}

const FrameWriter* find_frame_writer(std::string_view name) {
  for (const auto& w : frame_writers())
    if (w.name == name) return &w;
  return nullptr;
}

const FrameWriter& frame_writer(std::string_view name, const std::string& label) {
  if (const FrameWriter* w = find_frame_writer(name)) return *w;
  throw InputError(label + ": '" + std::string(name) + "' is not one of " + frame_writer_names());
}

std::string frame_writer_names(std::string_view separator) {
  std::string s;
  for (const auto& w : frame_writers()) s += (s.empty() ? "" : std::string(separator)) + std::string(w.name);
  return s;
}

bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i])), db = std::isdigit(static_cast<unsigned char>(b[j]));
    if (da && db) {
      // Compare digit runs by value: skip leading zeros, then length, then digits.
      std::size_t i0 = i, j0 = j;
      while (i0 < a.size() && a[i0] == '0') ++i0;
      while (j0 < b.size() && b[j0] == '0') ++j0;
      std::size_t i1 = i0, j1 = j0;
      while (i1 < a.size() && std::isdigit(static_cast<unsigned char>(a[i1]))) ++i1;
      while (j1 < b.size() && std::isdigit(static_cast<unsigned char>(b[j1]))) ++j1;
      if (i1 - i0 != j1 - j0) return i1 - i0 < j1 - j0;
      const int c = a.compare(i0, i1 - i0, b, j0, j1 - j0);
      if (c != 0) return c < 0;
      if (i1 - i != j1 - j) return i1 - i < j1 - j;  // same value: fewer leading zeros first
      i = i1;
      j = j1;
    } else {
      if (a[i] != b[j]) return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

std::vector<fs::path> list_frames(const fs::path& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) detail::fail(folder, "cannot list frames: folder does not exist");
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    const std::string name = e.path().filename().string();
    if (name.empty() || name.front() == '.') continue;
    if (!e.is_regular_file(ec) || !is_frame_file(e.path())) continue;
    out.push_back(e.path());
  }
  if (ec) detail::fail(folder, "cannot list frames: " + ec.message());
  std::sort(out.begin(), out.end(),
            [](const fs::path& a, const fs::path& b) { return natural_less(a.filename().string(), b.filename().string()); });
  return out;
}

}  // namespace starsim::io
