#pragma once
/// @file contour_estimator.hpp
/// The contour-error estimate the contouring controllers act on (DESIGN.md section 4):
/// eps = (I - t t^T)(Rc - P), the part of the error from the position P to a point Rc on (or
/// near) the path that is normal to the unit path tangent t there. Rc and t come from the
/// reference (`reference`, the paper's eq. 8) or from the foot point of P (`foot`).

#include <cstdint>
#include <string>

#include "contourlab/path.hpp"
#include "contourlab/types.hpp"

namespace contourlab {

/// Where the linearisation point Rc and its tangent t come from.
enum class ContourEstimator : std::uint8_t {
    reference = 0,  ///< Rc = R(k), t = unit commanded velocity at R(k) (biased by about r phi^2 / 2 on arcs)
    foot = 1,       ///< Rc = nearest path point Pc of the measured position, t = path tangent at Pc
};

/// "reference" or "foot".
std::string to_string(ContourEstimator estimator);
/// Parse "reference" or "foot"; throws Error otherwise.
ContourEstimator parse_estimator(const std::string& text);

/// Path coordinate (0 X, 1 Y, 2 Z, or -1 for none) of each machine axis.
using AxisCoordinates = Eigen::Matrix<int, Eigen::Dynamic, 1, 0, kMaxAxes, 1>;

/// Scale t to unit length in place; a (near-)zero t becomes exactly zero, so that the
/// projector I - t t^T turns into I (the machine stands: all of the error counts).
void normalise_tangent(AxisVector& t);

/// eps = (I - t t^T)(target - position), mm, for a unit or zero t.
void contour_estimate(const AxisVector& target, const AxisVector& position, const AxisVector& t, AxisVector& eps);

/// The point and unit tangent of path location (segment, s) in machine-axis coordinates.
/// Axes with no path coordinate take their entry of `fallback` (the axis command, mm) and a
/// zero tangent component.
/// @param path       the exact path
/// @param segment    segment index
/// @param s          arc length within the segment, mm
/// @param coords     path coordinate of each axis
/// @param fallback   axis values for axes off the path, mm (q entries)
/// @param point      out: q entries, mm
/// @param tangent    out: q entries, unit or zero
void path_point_in_axes(const Path& path, int segment, double s, const AxisCoordinates& coords, const double* fallback,
                        AxisVector& point, AxisVector& tangent);

/// Carry a foot point along the reference (DESIGN.md section 4, `foot` estimator): the path
/// location the same arc length behind R(i) as the foot point Pc is behind R(k).
class FootCarrier {
public:
    /// Remember the lag of the foot point (foot_segment, foot_s) behind the reference at
    /// (reference_segment, reference_s).
    void start(const Path& path, int reference_segment, double reference_s, int foot_segment, double foot_s);
    /// The carried location for the reference at (reference_segment, reference_s); stages
    /// are cheapest visited in order (the search starts at the previous answer).
    void locate(const Path& path, int reference_segment, double reference_s, int& segment, double& s);
    /// Arc length of the foot point behind the reference, mm (negative when ahead).
    double lag_mm() const { return lag_; }

private:
    double lag_ = 0;
    int hint_ = 0;
};

}  // namespace contourlab
