# The C++ step benchmark: the production RhcController against the straightforward
# fixed-size recursion in rhc_straightforward.hpp. Built from the source tree by
# add_subdirectory, with the same Release flags as the Python module, so both sides of the
# ratio are compiled alike. bench/rhc_bench.py configures, builds and runs it.
cmake_minimum_required(VERSION 3.18)
project(contourlab_rhc_bench LANGUAGES CXX)

set(CONTOURLAB_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(CONTOURLAB_BUILD_PYTHON OFF CACHE BOOL "" FORCE)
set(CONTOURLAB_INSTALL_CMAKE_PACKAGE OFF CACHE BOOL "" FORCE)
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../.. contourlab)

add_executable(rhc_bench rhc_bench.cpp)
target_link_libraries(rhc_bench PRIVATE contourlab::core)
