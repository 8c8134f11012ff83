# Benchmarks (issue 2, "Benchmark"): executables that print timings, never ctest tests.
add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE starsim::render CLI11::CLI11 TBB::tbb)
add_executable(bench_microstep bench_microstep.cpp)
target_link_libraries(bench_microstep PRIVATE starsim::experiments Eigen3::Eigen TBB::tbb)
