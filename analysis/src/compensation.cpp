// Applying compensation models to runs and to tables of centroids (compensation.h).
#include "starsim/analysis/compensation.h"

#include "starsim/core/error.h"

#include <cmath>

namespace starsim::analysis {

const char* domain_name(Domain d) { return d == Domain::Step ? "step" : "position"; }

namespace {
void require_position(const CompensationModel& m) {
  if (m.domain() != Domain::Position)
    throw ParamError("domain", "method '" + m.method() +
                                   "' is a step-domain model and cannot correct single "
                                   "centroids; integrate it first (integrate_step_model)");
}
}  // namespace

double correct(const CompensationModel& m, double along, double across) {
  require_position(m);
  return along - m.evaluate(subpixel(along), subpixel(across));
}

std::vector<double> corrected_positions(const CompensationModel& m, const AxisSeries& run) {
  require_position(m);
  if (m.axis() != run.axis)
    throw ParamError("axis", std::string("model is for axis ") + axis_name(m.axis()) +
                                 ", run is along " + axis_name(run.axis));
  if (m.uses_across() && !run.has_across())
    throw ParamError("across", "method '" + m.method() +
                                   "' needs the centroid across the motion, the run has none");
  std::vector<double> out(run.positions());
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = run.x[i] - m.evaluate(run.ux[i], run.has_across() ? run.uv[i] : 0.0);
  return out;
}

void CorrectionSet::validate() const {
  if (x) {
    if (x->axis() != Axis::X) throw ParamError("x", "the x correction is a y-axis model");
    if (x->domain() != Domain::Position)
      throw ParamError("x", "the x correction is a step-domain model; integrate it first");
  }
  if (y) {
    if (y->axis() != Axis::Y) throw ParamError("y", "the y correction is an x-axis model");
    if (y->domain() != Domain::Position)
      throw ParamError("y", "the y correction is a step-domain model; integrate it first");
  }
}

std::vector<Point2> compensate(const CorrectionSet& set, std::span<const Point2> c) {
  set.validate();
  std::vector<Point2> out(c.begin(), c.end());
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (!std::isfinite(c[i].x) || !std::isfinite(c[i].y))
      throw ParamError("centroids", "centroid " + std::to_string(i) + " is not finite");
    const double ux = subpixel(c[i].x), uy = subpixel(c[i].y);
    if (set.x) out[i].x = c[i].x - set.x->evaluate(ux, uy);
    if (set.y) out[i].y = c[i].y - set.y->evaluate(uy, ux);
  }
  return out;
}

std::vector<Point2> compensate(const CompensationModel& m, std::span<const Point2> c) {
  // Non-owning pointer: the set lives only for this call.
  const ModelPtr p(std::shared_ptr<const CompensationModel>{}, &m);
  CorrectionSet set;
  (m.axis() == Axis::X ? set.x : set.y) = p;
  return compensate(set, c);
}

}  // namespace starsim::analysis
