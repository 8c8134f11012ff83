# analysis depends only on core's image type and plain data, so it runs
# unchanged on real camera frames.
starsim_add_module(analysis
  SOURCES
    src/segment_background.cpp src/segment.cpp
    src/centroid.cpp src/centroid_threshold_cog.cpp src/centroid_cog.cpp src/centroid_squared_cog.cpp
    src/centroid_windowed.cpp src/centroid_gauss_fit.cpp src/centroid_factory.cpp src/crb.cpp
    src/fit.cpp src/compensation.cpp src/compensation_microstep.cpp src/compensation_series.cpp
    src/compensation_integrated.cpp src/compensation_fourier2d.cpp src/compensation_metrics.cpp
    src/compensation_json.cpp src/compensation_methods.cpp src/compensation_field.cpp src/background_map.cpp src/deblend.cpp src/extract.cpp src/attitude_solve.cpp src/star_id.cpp
  PUBLIC_DEPS starsim::core Eigen3::Eigen nlohmann_json::nlohmann_json)
