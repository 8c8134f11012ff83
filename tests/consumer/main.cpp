// Renders the embedded default scenario through the installed package and
// centroids its brightest star: proves headers, libraries and the exported
// dependencies are complete.
#include <cstdio>

#include "starsim/analysis/centroid_cog.h"
#include "starsim/render/scene.h"
#include "starsim/scene/scenario.h"

int main() {
  const starsim::render::Scene scene(starsim::scene::default_scenario());
  const auto img = scene.render(0, 1);
  const auto& s = scene.stars().front();
  starsim::analysis::CogParams p;
  p.threshold_dn = 150;
  p.background_dn = 100;
  const auto c = starsim::analysis::Cog(p).compute(
      img, starsim::analysis::square_window(int(s.x_px + 0.5), int(s.y_px + 0.5), 4));
  std::printf("star 0 true (%.3f, %.3f) measured (%.3f, %.3f)\n", s.x_px, s.y_px, c.x, c.y);
  return c.ok() && std::abs(c.x - s.x_px) < 0.3 && std::abs(c.y - s.y_px) < 0.3 ? 0 : 1;
}
