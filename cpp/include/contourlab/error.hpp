#pragma once
/// @file error.hpp
/// The one exception type the contourlab core throws.

#include <stdexcept>
#include <string>

namespace contourlab {

/// Thrown for invalid arguments, models or configurations (never from inside the control
/// loop, which reports numerical trouble through a status instead). Python sees it as
/// `contourlab.CoreError`, a subclass of `ValueError`.
class Error : public std::invalid_argument {
public:
    using std::invalid_argument::invalid_argument;
};

}  // namespace contourlab
