#include "contourlab/contour_estimator.hpp"

#include <cmath>

#include "contourlab/error.hpp"

namespace contourlab {

namespace {
// Below this norm a tangent carries no direction: the planner writes zeros for standing
// samples and a degenerate projection would amplify rounding noise.
constexpr double kTangentEpsilon = 1e-12;
}  // namespace

std::string to_string(ContourEstimator estimator) {
    return estimator == ContourEstimator::foot ? "foot" : "reference";
}

ContourEstimator parse_estimator(const std::string& text) {
    if (text == "reference") return ContourEstimator::reference;
    if (text == "foot") return ContourEstimator::foot;
    throw Error("contour-error estimator must be 'reference' or 'foot', got '" + text + "'");
}

void normalise_tangent(AxisVector& t) {
    const double norm = t.norm();
    if (norm > kTangentEpsilon && std::isfinite(norm))
        t /= norm;
    else
        t.setZero();
}

void contour_estimate(const AxisVector& target, const AxisVector& position, const AxisVector& t, AxisVector& eps) {
    eps = target - position;
    eps -= t * t.dot(eps);
}

void path_point_in_axes(const Path& path, int segment, double s, const AxisCoordinates& coords, const double* fallback,
                        AxisVector& point, AxisVector& tangent) {
    const Segment& seg = path.segment(segment);
    const Vector3 p = seg.point(s);
    const Vector3 t = seg.tangent(s);
    for (int a = 0; a < coords.size(); ++a) {
        const int c = coords[a];
        point[a] = c >= 0 ? p[c] : fallback[a];
        tangent[a] = c >= 0 ? t[c] : 0.0;
    }
    // The path's tangent is unit in XYZ; it is renormalised in case the machine lacks an
    // axis the segment moves along.
    normalise_tangent(tangent);
}

void FootCarrier::start(const Path& path, int reference_segment, double reference_s, int foot_segment, double foot_s) {
    lag_ = (path.offset(reference_segment) + reference_s) - (path.offset(foot_segment) + foot_s);
    hint_ = foot_segment;
}

void FootCarrier::locate(const Path& path, int reference_segment, double reference_s, int& segment, double& s) {
    const double target = path.offset(reference_segment) + reference_s - lag_;
    path.locate(target, hint_, segment, s);
    hint_ = segment;
}

}  // namespace contourlab
