#include <memory>

#include "starsim/optics/field_stretch.h"
#include "starsim/scene/scenario.h"

namespace starsim::scene {

namespace {

// The PSF on axis (no field dependence).
optics::PsfPtr base_psf(const PsfSpec& p) {
  switch (p.model) {
    case PsfModel::Gaussian:
      return std::make_shared<optics::GaussianPsf>(p.gaussian, p.quadrature);
    case PsfModel::Airy:
      return std::make_shared<optics::AiryPsf>(p.airy, p.quadrature);
    case PsfModel::Defocus: {
      optics::DefocusNumerics n;
      n.quadrature = p.quadrature;
      if (p.table_samples_per_scale > 0) n.table_samples_per_scale = p.table_samples_per_scale;
      if (p.defocus_airy_core) return std::make_shared<optics::DefocusPsf>(p.defocus, p.airy, n);
      return std::make_shared<optics::DefocusPsf>(p.defocus, p.gaussian, n);
    }
    case PsfModel::Polychromatic: {
      optics::PolychromaticNumerics n;
      n.quadrature = p.quadrature;
      if (p.table_samples_per_scale > 0) n.table_samples_per_scale = p.table_samples_per_scale;
      if (p.defocus.blur_diameter_px > 0)
        return std::make_shared<optics::PolychromaticPsf>(p.polychromatic, p.airy, p.defocus, n);
      return std::make_shared<optics::PolychromaticPsf>(p.polychromatic, p.airy, n);
    }
    case PsfModel::Tabulated:
      return std::make_shared<optics::TabulatedPsf>(*p.table, p.tabulated);
  }
  return nullptr;
}

}  // namespace

optics::PsfPtr build_psf(const PsfSpec& p, double field_x_deg, double field_y_deg) {
  if (!p.field_dependent) return base_psf(p);
  if (p.model == PsfModel::Gaussian) {
    // A circular base: field.h's model (exact, as before); elliptical: covariances add.
    if (p.gaussian.sigma_x_px == p.gaussian.sigma_y_px)
      return optics::FieldPsfModel(p.field, p.quadrature).at(field_x_deg, field_y_deg);
    return optics::field_psf_at(p.field, p.gaussian, field_x_deg, field_y_deg, p.quadrature);
  }
  return optics::field_psf_at(p.field, base_psf(p), field_x_deg, field_y_deg, p.quadrature);
}

}  // namespace starsim::scene
