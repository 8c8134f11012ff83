// libFuzzer target: frame files as `starsim extract` reads them,
// starsim::io::read_frame_file (FITS through cfitsio; PNG and EXR through the
// OpenImageIO plugin), then analysis::extract on frames up to 128 x 128 px.
//
// Input: one byte choosing the format (0: .fits, 1: .png, 2: .exr, by value
// mod 3), then the file's bytes, written to a temporary file. Expected
// failures are starsim::InputError (bad file) and OutputError (the plugin
// cannot be loaded); any other exception, crash, sanitizer report or hang is
// a finding. An accepted frame must have the size it claims.
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "fuzz_common.h"
#include "starsim/analysis/extract.h"
#include "starsim/core/error.h"
#include "starsim/io/frames.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const char* const ext[] = {".fits", ".png", ".exr"};
  const std::string path = starsim_fuzz::empty_base_dir() + "/frame" + ext[data[0] % 3];
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data + 1), std::streamsize(size - 1));
  }
  starsim::io::FrameFile ff;
  try {
    ff = starsim::io::read_frame_file(path);
  } catch (const starsim::InputError& e) {
    starsim_fuzz::note(e.what());
    return 0;
  } catch (const starsim::OutputError& e) {
    starsim_fuzz::note(e.what());
    return 0;
  }
  starsim_fuzz::note("accepted");
  const auto& img = ff.image;
  if (img.width() < 1 || img.height() < 1 || img.size() != std::size_t(img.width()) * std::size_t(img.height()))
    starsim_fuzz::property_failed("an accepted frame has an impossible size", path);
  if (img.width() <= 128 && img.height() <= 128) {
    starsim::analysis::ExtractParams p;
    p.background.box_px = 16;
    try {
      (void)starsim::analysis::extract(img, p);
    } catch (const std::invalid_argument& e) {  // e.g. no background box with finite pixels
      starsim_fuzz::note(e.what());
    }
  }
  return 0;
}
