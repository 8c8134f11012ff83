#pragma once
// Umbrella header of the optics module.
#include "starsim/optics/airy.h"
#include "starsim/optics/camera.h"
#include "starsim/optics/defocus.h"
#include "starsim/optics/field.h"
#include "starsim/optics/gaussian.h"
#include "starsim/optics/gaussian_mixture.h"
#include "starsim/optics/photometry.h"
#include "starsim/optics/polychromatic.h"
#include "starsim/optics/psf.h"
#include "starsim/optics/quadrature.h"
#include "starsim/optics/radial.h"
#include "starsim/optics/tabulated.h"
