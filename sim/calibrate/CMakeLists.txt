# calibrate: fits a micro-step scenario's unknown parameters to measured
# figures or curves (`starsim calibrate`), with NLopt's derivative-free
# optimisers (a global method, then a local one) and a Gauss-Newton curvature
# analysis of what the targets determine.
starsim_add_module(calibrate
  SOURCES src/calibrate_spec.cpp src/calibrate.cpp src/calibrate_report.cpp
  PUBLIC_DEPS starsim::experiments starsim::study
  PRIVATE_DEPS ${NLOPT_LIBRARY} Eigen3::Eigen TBB::tbb nlohmann_json::nlohmann_json)
target_include_directories(starsim_calibrate PRIVATE ${NLOPT_INCLUDE_DIR})
