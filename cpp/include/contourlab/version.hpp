#pragma once
/// @file version.hpp
/// The project's version, written here once: CMake and the Python wheel read it from this line.

namespace contourlab {
inline constexpr const char* kVersion = "0.1.0";
}
