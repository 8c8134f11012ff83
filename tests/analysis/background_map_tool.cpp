// background_map_tool FRAME.fits LEVEL.fits RMS.fits [BOX_PX FILTER_BOXES]:
// the mesh background and noise maps of a frame (analysis/background_map.h)
// as float FITS images, for tests/cli/extract_oracles.py to compare with SEP.
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "starsim/analysis/background_map.h"
#include "starsim/io/fits.h"

int main(int argc, char** argv) {
  if (argc != 4 && argc != 6) {
    std::fprintf(stderr, "usage: background_map_tool FRAME.fits LEVEL.fits RMS.fits [BOX_PX FILTER_BOXES]\n");
    return 2;
  }
  try {
    const auto frame = starsim::io::read_fits(argv[1]);
    starsim::analysis::BackgroundMapParams p;
    if (argc == 6) {
      p.box_px = std::atoi(argv[4]);
      p.filter_boxes = std::atoi(argv[5]);
    }
    const auto m = starsim::analysis::estimate_background_map(frame.image, p);
    starsim::io::FrameMeta meta;  // float data
    meta.bunit = frame.meta.bunit;
    starsim::io::write_fits(argv[2], m.level, meta);
    starsim::io::write_fits(argv[3], m.rms, meta);
    std::printf("%.9g %.9g\n", m.global_level, m.global_rms);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "background_map_tool: %s\n", e.what());
    return 1;
  }
  return 0;
}
