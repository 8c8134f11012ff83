#pragma once
// Scene: what the renderer needs, built from parts (camera, detector, render
// settings, exposure: SceneParts) and a star source (the stars of one
// exposure, each with its pixel position, electrons and PSF). The one render
// path of every experiment: `starsim render` builds a scene from a scenario
// (its fixed [[star]] tables: fixed_stars), the micro-step experiment one per
// turntable position (a single stepped star: point_star). Immutable; rendering
// any window is a pure function of (scene, window, seed, frame).
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "starsim/core/image.h"
#include "starsim/detector/detector.h"
#include "starsim/optics/camera.h"
#include "starsim/optics/psf.h"
#include "starsim/scene/scenario.h"

namespace starsim::render {

// One point of a moving star's track during the exposure: its position and
// the share of the exposure's electrons it stands for (a quadrature weight).
struct TrackSample {
  double x_px = 0, y_px = 0;
  double weight = 0;
};

struct StarInstance {
  std::int64_t id = 0;
  double x_px = 0, y_px = 0;                   // true position (light centroid), 0-based pixels
  double field_x_deg = 0, field_y_deg = 0;     // direction (camera model)
  double electrons = 0;                        // photo-electrons per exposure, 100% fill factor, after the
                                               // camera's relative illumination at its field point
  std::optional<double> magnitude;
  optics::PsfPtr psf;
  double window_radius_px = 0;                 // half-size of the star's render window
  bool window_capped = false;                  // render.max_radius_px holds less than 1 - flux_eps
  bool in_frame = true;                        // (x_px, y_px) in [-0.5, W - 0.5) x [-0.5, H - 0.5)
  double flux_in_frame_e = 0;                  // electrons on the frame inside the window (100% fill)
  // Motion smear: when not empty, the star is the weighted sum of its PSF at
  // these points (weights sum to 1; x_px, y_px is then their weighted mean,
  // the light centroid of the track); empty: a static star at (x_px, y_px).
  std::vector<TrackSample> track;
};

// Adds a star instance (static or along its track) to `img`.
void add_instance(ImageD& img, const StarInstance& star, const optics::PixelAperture& aperture);
// Rows the instance's windows can touch: [y_lo, y_hi] (px).
void instance_rows(const StarInstance& star, double& y_lo, double& y_hi);
// Electrons of the instance on the pixels of `frame` inside its windows (100% fill).
double instance_flux_on(const StarInstance& star, const Window& frame);

// Adds electrons * (PSF integrated over each pixel's photosensitive area) to
// the window image `img` for a star at (x, y): exact pixel integration of
// docs/physics.md section 4. The star's window is the square of
// half-size min(psf.radius(flux_eps), max_radius_px) around it.
void add_star(ImageD& img, const optics::Psf& psf, double x_px, double y_px, double electrons,
              const optics::PixelAperture& aperture, const scene::RenderSettings& settings);
// The same with the window half-size given (px).
void add_star(ImageD& img, const optics::Psf& psf, double x_px, double y_px, double electrons,
              const optics::PixelAperture& aperture, double radius_px);
// Half-size of a star's render window: the smallest r <= max_radius_px with at
// most flux_eps of the flux outside the square [-r, r]^2 around the star
// (psf.radius(flux_eps), grown when the model's radius hint leaves more
// outside, as for an Airy tail). capped: even max_radius_px leaves more out.
struct WindowSize {
  double radius_px = 0;
  bool capped = false;
};
WindowSize window_size(const optics::Psf& psf, const scene::RenderSettings& settings);
double window_radius_px(const optics::Psf& psf, const scene::RenderSettings& settings);
// The pixels of the star window of half-size r around (x, y) that lie in
// `bounds` (empty if none); safe for any finite position.
Window star_window(double x_px, double y_px, double radius_px, const Window& bounds);
// Fraction of the PSF's flux on the pixels of `w` (100% fill factor).
double flux_fraction_on(const optics::Psf& psf, double x_px, double y_px, const Window& w);

// Everything a scene holds besides its stars.
struct SceneParts {
  optics::Camera camera;
  detector::DetectorParams detector;
  scene::RenderSettings render;
  double exposure_s = 0.1;
  // The parts of a scenario (camera_model(), [detector], [render], scene.exposure_s).
  static SceneParts of(const scene::Scenario& s);
};

// A star source of one known star (the micro-step experiment's stepped star):
// position (px), electrons per exposure (100% fill factor) and its PSF; the
// window half-size radius_px as window_size() gives it (computed once by the caller).
StarInstance point_star(double x_px, double y_px, double electrons, optics::PsfPtr psf, double radius_px);

class Scene {
 public:
  // The scenario's parts and its fixed stars ([[star]]), with a warning per
  // star that is not fully rendered.
  explicit Scene(const scene::Scenario& scenario);
  // A scene from parts and any star source (no warnings are computed).
  Scene(SceneParts parts, std::vector<StarInstance> stars);
  // The same parts (and detector, shared) with other stars: one exposure of
  // a moving source, without rebuilding the detector.
  Scene with_stars(std::vector<StarInstance> stars) const;
  const SceneParts& parts() const { return parts_; }
  double exposure_s() const { return parts_.exposure_s; }
  const scene::RenderSettings& settings() const { return parts_.render; }
  const optics::Camera& camera() const { return parts_.camera; }
  const detector::Detector& detector() const { return *detector_; }
  const std::vector<StarInstance>& stars() const { return stars_; }
  // One line per star that is not fully rendered: outside the frame, cut by
  // the frame edge, or by render.max_radius_px (more than flux_eps lost).
  const std::vector<std::string>& warnings() const { return warnings_; }
  Window frame() const { return detector_->frame(); }

  // Expected photo-electrons per pixel (fill factor applied, before PRNU) on `w`.
  ImageD expected_electrons(const Window& w) const;
  // The noisy DN frame `frame` on window w (full frame by default).
  ImageF render(std::uint32_t frame, std::uint64_t seed, const Window& w) const;
  // The same into a caller-owned image (its window is the region; reuse it
  // across frames to avoid page faults). The frame is rendered in bands of
  // rows, in parallel, without a full-frame expected-electrons image; the
  // result is identical to render(). `patterns`, if given, must come from
  // detector().fixed_pattern(seed, W) with W covering out.window().
  void render_into(ImageF& out, std::uint32_t frame, std::uint64_t seed,
                   const detector::FixedPattern* patterns = nullptr) const;
  ImageF render(std::uint32_t frame, std::uint64_t seed) const { return render(frame, seed, this->frame()); }

 private:
  SceneParts parts_;
  std::shared_ptr<const detector::Detector> detector_;
  std::vector<StarInstance> stars_;
  std::vector<std::string> warnings_;
  void note_flux(const StarInstance& star, const std::string& where);
};

}  // namespace starsim::render
