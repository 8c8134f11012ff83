#pragma once
// Internal to the field-grid sources (not installed).
#include "starsim/study/fieldgrid.h"

namespace starsim::study::detail {

// Fills r.summary, r.findings and r.field_recovery from r.cells (fieldgrid_findings.cpp).
void summarise_fieldgrid(FieldGridResults& r);

// The headline metric of a scenario.
GridMetric headline_metric(const FieldGridScenario& s);

}  // namespace starsim::study::detail
