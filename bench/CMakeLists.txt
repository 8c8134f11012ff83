# Benchmarks (issue 2, "Benchmark"): executables that print timings, never ctest tests.
add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE starsim::render CLI11::CLI11 TBB::tbb)
add_executable(bench_microstep bench_microstep.cpp)
target_link_libraries(bench_microstep PRIVATE starsim::experiments Eigen3::Eigen TBB::tbb)
add_executable(bench_sweep bench_sweep.cpp)
target_link_libraries(bench_sweep PRIVATE starsim::study TBB::tbb)
target_compile_definitions(bench_sweep PRIVATE STARSIM_CLI="$<TARGET_FILE:starsim_cli>")
add_dependencies(bench_sweep starsim_cli)
