# analysis depends only on core's image type and plain data (runs on real frames).
# Two engineers work here at once: segmentation/centroiding (segment*.cpp,
# centroid*.cpp, crb*.cpp) and compensation (compensation*.cpp, fit*.cpp).
file(GLOB _analysis_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(NOT _analysis_sources)
  return()
endif()
starsim_add_module(analysis SOURCES ${_analysis_sources}
  PUBLIC_DEPS starsim::core Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS opencv_core opencv_imgproc)
target_include_directories(starsim_analysis SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
