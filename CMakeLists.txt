cmake_minimum_required(VERSION 3.18)

# The version is written once, in cpp/include/contourlab/version.hpp: CMake reads it here,
# scikit-build-core reads it for the wheel (pyproject.toml), Python gets it from _core.
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/cpp/include/contourlab/version.hpp" _contourlab_version_line
     REGEX "kVersion = \"[0-9.]+\"")
string(REGEX MATCH "[0-9]+\\.[0-9]+\\.[0-9]+" _contourlab_version "${_contourlab_version_line}")
project(contourlab VERSION ${_contourlab_version} LANGUAGES CXX)

option(CONTOURLAB_BUILD_PYTHON "Build the pybind11 module contourlab._core" OFF)
option(CONTOURLAB_BUILD_TESTS "Build the C++ unit tests (ctest)" ON)
option(CONTOURLAB_INSTALL_CMAKE_PACKAGE "Install headers, library and the CMake package" ON)
option(CONTOURLAB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

include(GNUInstallDirs)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Eigen 3.4: from the system, or from the PyPI package cmeel-eigen, which installs it under
# <site-packages>/cmeel.prefix. Look there under every prefix we were given and under the
# running Python's site-packages (pip's isolated build environment included).
set(_contourlab_prefixes ${CMAKE_PREFIX_PATH})
find_package(Python COMPONENTS Interpreter QUIET)
if(Python_EXECUTABLE)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c
      "import site, sys; print(';'.join(site.getsitepackages() + [p for p in sys.path if p]))"
    OUTPUT_VARIABLE _contourlab_site OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  list(APPEND _contourlab_prefixes ${_contourlab_site})
endif()
foreach(_prefix IN LISTS _contourlab_prefixes)
  if(EXISTS "${_prefix}/cmeel.prefix")
    list(APPEND CMAKE_PREFIX_PATH "${_prefix}/cmeel.prefix")
  endif()
endforeach()
find_package(Eigen3 3.4 REQUIRED CONFIG)

add_library(contourlab_core
  cpp/src/axis_model.cpp
  cpp/src/plant.cpp
  cpp/src/machine.cpp
  cpp/src/path.cpp
  cpp/src/foot_tracker.cpp
  cpp/src/simulation.cpp
  cpp/src/contour_estimator.cpp
  cpp/src/rhc_controller.cpp
  cpp/src/small_solvers.cpp
  cpp/src/feedforward_controller.cpp
  cpp/src/cross_coupled_controller.cpp
)
add_library(contourlab::core ALIAS contourlab_core)
set_target_properties(contourlab_core PROPERTIES
  OUTPUT_NAME contourlab
  EXPORT_NAME core
  POSITION_INDEPENDENT_CODE ON
  VERSION ${PROJECT_VERSION})
target_include_directories(contourlab_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(contourlab_core PUBLIC Eigen3::Eigen)
target_compile_features(contourlab_core PUBLIC cxx_std_17)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(contourlab_core PRIVATE -Wall -Wextra -Wpedantic)
endif()
if(CONTOURLAB_SANITIZE)
  target_compile_options(contourlab_core PUBLIC -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(contourlab_core PUBLIC -fsanitize=address,undefined)
endif()

if(CONTOURLAB_BUILD_PYTHON)
  find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core MODULE cpp/bindings/module.cpp cpp/bindings/controllers.cpp)
  target_link_libraries(_core PRIVATE contourlab::core)
  # The flags the core was compiled with, for `contourlab bench` to report.
  string(TOUPPER "${CMAKE_BUILD_TYPE}" _contourlab_build_type)
  string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_contourlab_build_type}}" _contourlab_cxx_flags)
  target_compile_definitions(_core PRIVATE CONTOURLAB_CXX_FLAGS="${_contourlab_cxx_flags}")
  install(TARGETS _core DESTINATION contourlab)
  # The paper's programs travel with the wheel, so `contourlab paper` runs from any install.
  install(FILES gcode/paper/line.nc gcode/paper/circle.nc DESTINATION contourlab/programs/paper)
endif()

if(CONTOURLAB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(cpp/tests)
endif()

if(CONTOURLAB_INSTALL_CMAKE_PACKAGE)
  include(CMakePackageConfigHelpers)
  install(TARGETS contourlab_core EXPORT contourlabTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY cpp/include/contourlab DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT contourlabTargets NAMESPACE contourlab::
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/contourlab)
  configure_package_config_file(cmake/contourlabConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/contourlabConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/contourlab)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/contourlabConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/contourlabConfig.cmake
    ${CMAKE_CURRENT_BINARY_DIR}/contourlabConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/contourlab)
endif()
