# A downstream project that uses the installed starsim package. Built by the
# ctest test "consumer_package_builds" (tests/consumer/run.cmake).
cmake_minimum_required(VERSION 3.25)
project(starsim_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(starsim 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE starsim::render starsim::analysis)
