#pragma once
// The compensation methods starsim fits, declared once. Every list of method
// names (scenario validation and its messages, the order of report rows and
// of sweep results, the field grid's subset) is read from this table.
//
// | name       | corrects  | fitted to                                      | field grid | form                   |
// |------------|-----------|------------------------------------------------|------------|------------------------|
// | polynomial | steps     | DX against UX, order 7                         | yes        | Eq. 10 of Hu 2017      |
// | sine       | steps     | DX against UX, one harmonic                    | yes        | Wei et al. 2013        |
// | fourier    | steps     | DX against UX, K harmonics                     | yes        | compensation_series.h  |
// | integrated | positions | one run's polynomial, integrated over the step | no         | compensation_integrated.h |
// | position   | positions | centroid error against UX, K harmonics         | yes        | compensation_series.h  |
// | fourier2d  | positions | centroid error against (UX, UY), Ku x Kv       | yes        | compensation_fourier2d.h |
// A step-domain method is judged by std(DX), a position-domain one by the
// sigma of the position error (a step correction leaves positions undefined).
#include <string>
#include <string_view>
#include <vector>

namespace starsim::analysis {

enum class CompensationDomain {
  Step,      // corrects the steps DX of the seed's series (Eq. 6-10)
  Position,  // corrects each centroid (needs truth to fit, or a step model to integrate)
};

struct CompensationMethod {
  std::string_view name;
  CompensationDomain domain;
  bool field_grid;  // fitted per cell by the field grid
  // The metric that judges it: "std_dx" (Step) or "sigma_error" (Position).
  std::string_view metric() const { return domain == CompensationDomain::Step ? "std_dx" : "sigma_error"; }
};

// Every method, in the order reports list them.
const std::vector<CompensationMethod>& compensation_methods();
// The method of that name; nullptr when there is none.
const CompensationMethod* find_compensation_method(std::string_view name);
// The names, in order (only the field grid's when `field_grid_only`).
std::vector<std::string> compensation_method_names(bool field_grid_only = false);
// "polynomial, sine, fourier, ..." for messages.
std::string compensation_method_list(bool field_grid_only = false);

}  // namespace starsim::analysis
