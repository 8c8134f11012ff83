#pragma once
// The compensation methods starsim fits, declared once. Every list of method
// names (scenario validation and its messages, the order of report rows and
// of sweep results, the field grid's subset) is read from this table.
//
// | name       | fitted to                                     | field grid | form (compensation_*.h)     |
// |------------|-----------------------------------------------|------------|-----------------------------|
// | polynomial | DX against UX, order 7                        | yes        | Eq. 10 of Hu et al. 2017    |
// | sine       | DX against UX, one harmonic                   | yes        | Wei et al. 2013             |
// | fourier    | DX against UX, K harmonics                    | yes        | Fourier series of DX(UX)    |
// | integrated | one run's polynomial, integrated to positions | no         | compensation_integrated.h   |
// | position   | centroid error against the sub-pixel phase    | yes        | Fourier series, K harmonics |
// | fourier2d  | DX against (UX, UY), Ku x Kv harmonics        | yes        | compensation_fourier2d.h    |
#include <string>
#include <string_view>
#include <vector>

namespace starsim::analysis {

enum class CompensationDomain {
  Step,      // the step-domain series DX(UX) of the seed (Eq. 6-10)
  Position,  // the centroid's error against its sub-pixel phase
  Plane,     // DX against both sub-pixel coordinates
};

struct CompensationMethod {
  std::string_view name;
  CompensationDomain domain;
  bool field_grid;  // fitted per cell by the field grid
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
