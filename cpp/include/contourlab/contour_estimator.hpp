#pragma once
/// @file contour_estimator.hpp
/// The contour-error estimate the contouring controllers act on (docs/design.md section 4.3):
/// eps = (I - t t^T)(Rc - P), the part of the error from the position P to a point Rc on (or
/// near) the path that is normal to the unit path tangent t there. Rc and t come from the
/// reference (`reference`, the paper's eq. 8) or from the foot point of P (`foot`).

#include <cmath>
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

/// Path coordinate (0 X, 1 Y, 2 Z, 3 ... 8 A B C U V W, or -1 for none) of each machine axis.
using AxisCoordinates = Eigen::Matrix<int, Eigen::Dynamic, 1, 0, kMaxAxes, 1>;

/// Below this norm a tangent carries no direction: the planner writes zeros for standing
/// samples and a degenerate projection would amplify rounding noise.
inline constexpr double kTangentEpsilon = 1e-12;

/// Scale t to unit length in place; a (near-)zero t becomes exactly zero, so that the
/// projector I - t t^T turns into I (the machine stands: all of the error counts).
/// Inline and for any Eigen vector (an AxisVector, or one of a size known at compile time):
/// the controllers call it for every stage of every step.
template <class Vector>
inline void normalise_tangent(Vector& t) {
    double squared = 0;
    for (Eigen::Index i = 0; i < t.size(); ++i) squared += t[i] * t[i];
    const double norm = std::sqrt(squared);
    if (norm > kTangentEpsilon && std::isfinite(norm)) {
        // Divided, not multiplied by 1/norm: a one-axis tangent must come out exactly +-1
        // (so that M = 1 - t^2 is exactly 0, as in the numpy oracle).
        if (norm != 1.0)
            for (Eigen::Index i = 0; i < t.size(); ++i) t[i] /= norm;
    } else {
        t.setZero();
    }
}

/// eps = (I - t t^T)(target - position), mm, for a unit or zero t.
void contour_estimate(const AxisVector& target, const AxisVector& position, const AxisVector& t, AxisVector& eps);

/// The point and unit tangent of path location (segment, s) in machine-axis coordinates.
/// Axes with no path coordinate, or one the path lacks, take their entry of `fallback` (the
/// axis command, mm) and a zero tangent component. Extra coordinates (A ... W) are linear in s
/// along the segment; the tangent is the unit joint-space tangent over the machine's axes.
/// @param path       the exact path
/// @param segment    segment index
/// @param s          arc length within the segment, mm
/// @param coords     path coordinate of each axis
/// @param fallback   axis values for axes off the path, mm (q entries)
/// @param point      out: q entries, mm
/// @param tangent    out: q entries, unit or zero
/// @param cache      optional: the angle of the previous call, for consecutive points on an
///                   arc (Segment::point_tangent)
void path_point_in_axes(const Path& path, int segment, double s, const AxisCoordinates& coords, const double* fallback,
                        AxisVector& point, AxisVector& tangent, Segment::AngleCache* cache = nullptr);

/// Carry a foot point along the reference (docs/design.md section 4.3, `foot` estimator): the path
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

    /// locate() and path_point_in_axes() for a run of stages: the carried location of each
    /// reference row (reference_segment[i], reference_s[i]), i < rows, and its point and unit
    /// tangent in axis coordinates, into point and tangent (rows x q, row-major), and the
    /// arc length from it forward to the reference row into lag (rows entries, mm; the
    /// carried lag except where the path's start clamps it). fallback holds the axis values
    /// for axes off the path (rows x q). The same results as the two calls, without their
    /// per-stage overhead (the stages step along one segment mostly).
    void carry(const Path& path, const int* reference_segment, const double* reference_s, int rows,
               const AxisCoordinates& coords, const double* fallback, double* point, double* tangent, double* lag);

private:
    double lag_ = 0;
    int hint_ = 0;
};

}  // namespace contourlab
