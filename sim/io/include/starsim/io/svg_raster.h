#pragma once
// SVG -> PNG with librsvg and cairo, so that every plot is drawn once (as
// SVG) and its PNG shows exactly the same figure. The PNG is encoded in
// memory (written by the caller, atomically); it depends only on the SVG and
// the installed fonts (DejaVu on Debian), never on the clock.
#include <string_view>
#include <vector>

namespace starsim::io {

// PNG of the SVG at its own size times `scale`. OutputError when librsvg
// cannot read the document (a bug in the plot writer) or cairo fails.
std::vector<unsigned char> svg_to_png(std::string_view svg, double scale = 1.0);

}  // namespace starsim::io
