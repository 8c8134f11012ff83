#pragma once
// Internal to the field-grid sources (not installed).
#include "starsim/study/fieldgrid.h"

namespace starsim::study::detail {

// Fills r.summary, r.findings and r.field_recovery from r.cells (fieldgrid_findings.cpp).
void summarise_fieldgrid(FieldGridResults& r);

// One policy x method, in the order the cells list them: none first, then per
// method centre, point (not for fourier2d) and field.
struct Combo {
  std::string policy, method;
};
std::vector<Combo> policy_combos(const FieldGridScenario& s);

// The headline metric of a scenario.
GridMetric headline_metric(const FieldGridScenario& s);

}  // namespace starsim::study::detail
