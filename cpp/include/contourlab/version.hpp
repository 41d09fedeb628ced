#pragma once
/// @file version.hpp

namespace contourlab {
inline constexpr const char* kVersion = "0.1.0";
}
