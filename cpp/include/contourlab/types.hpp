#pragma once
/// @file types.hpp
/// Eigen types shared across the core.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace contourlab {

/// Most axes a machine may have.
inline constexpr int kMaxAxes = 6;

using Vector3 = Eigen::Vector3d;
/// One row per control step, one column per axis: the layout numpy uses for (steps, axes).
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
/// Axis-sized vector with storage for up to kMaxAxes, so no heap allocation happens.
using AxisVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxAxes, 1>;
/// Axis-by-axis matrix, storage fixed at kMaxAxes x kMaxAxes.
using AxisMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxAxes, kMaxAxes>;

}  // namespace contourlab
