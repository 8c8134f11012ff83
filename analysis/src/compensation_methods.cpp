// The table of compensation methods (compensation_methods.h).
#include "starsim/analysis/compensation_methods.h"

namespace starsim::analysis {

const std::vector<CompensationMethod>& compensation_methods() {
  static const std::vector<CompensationMethod> m{
      {"polynomial", CompensationDomain::Step, true},     {"sine", CompensationDomain::Step, true},
      {"fourier", CompensationDomain::Step, true},        {"integrated", CompensationDomain::Position, false},
      {"position", CompensationDomain::Position, true},   {"fourier2d", CompensationDomain::Position, true},
  };
  return m;
}

const CompensationMethod* find_compensation_method(std::string_view name) {
  for (const auto& m : compensation_methods())
    if (m.name == name) return &m;
  return nullptr;
}

std::vector<std::string> compensation_method_names(bool field_grid_only) {
  std::vector<std::string> n;
  for (const auto& m : compensation_methods())
    if (m.field_grid || !field_grid_only) n.emplace_back(m.name);
  return n;
}

std::string compensation_method_list(bool field_grid_only) {
  std::string s;
  for (const auto& n : compensation_method_names(field_grid_only)) s += (s.empty() ? "" : ", ") + n;
  return s;
}

}  // namespace starsim::analysis
