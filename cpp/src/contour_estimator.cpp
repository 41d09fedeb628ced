#include "contourlab/contour_estimator.hpp"

#include <algorithm>
#include <cmath>

#include "contourlab/error.hpp"

namespace contourlab {

std::string to_string(ContourEstimator estimator) {
    return estimator == ContourEstimator::foot ? "foot" : "reference";
}

ContourEstimator parse_estimator(const std::string& text) {
    if (text == "reference") return ContourEstimator::reference;
    if (text == "foot") return ContourEstimator::foot;
    throw Error("contour-error estimator must be 'reference' or 'foot', got '" + text + "'");
}

void contour_estimate(const AxisVector& target, const AxisVector& position, const AxisVector& t, AxisVector& eps) {
    eps = target - position;
    eps -= t * t.dot(eps);
}

void path_point_in_axes(const Path& path, int segment, double s, const AxisCoordinates& coords, const double* fallback,
                        AxisVector& point, AxisVector& tangent, Segment::AngleCache* cache) {
    Vector3 p, t;
    path.segment(segment).point_tangent(s, p, t, cache);
    unsigned seen = 0;
    bool renormalise = false;
    for (int a = 0; a < coords.size(); ++a) {
        const int c = coords[a];
        const int slot = c >= 3 ? path.extra_slot(c) : -1;
        if (c >= 0 && c < 3) {
            point[a] = p[c];
            tangent[a] = t[c];
        } else if (slot >= 0) {
            point[a] = path.extra(segment, slot, s);
            tangent[a] = path.extra_rate(segment, slot);
            // X Y Z's tangent is unit alone: a moving extra makes the joint tangent longer.
            renormalise = renormalise || tangent[a] != 0.0;
        } else {
            point[a] = fallback[a];
            tangent[a] = 0.0;
        }
        if (c >= 0 && (c < 3 || slot >= 0)) {
            renormalise = renormalise || ((seen >> c) & 1u);  // a coordinate on two axes
            seen |= 1u << c;
        }
    }
    // The path's tangent is unit in XYZ; it is renormalised when the machine lacks an axis
    // the segment moves along (or drives one coordinate with two axes).
    for (int c = 0; c < 3; ++c) renormalise = renormalise || (!((seen >> c) & 1u) && t[c] != 0.0);
    if (renormalise) normalise_tangent(tangent);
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

void FootCarrier::carry(const Path& path, const int* reference_segment, const double* reference_s, int rows,
                        const AxisCoordinates& coords, const double* fallback, double* point, double* tangent,
                        double* lag) {
    const std::vector<double>& offsets = path.offsets();
    const std::vector<Segment>& segments = path.segments();
    const int q = static_cast<int>(coords.size());
    unsigned seen = 0;
    bool twice = false;
    int slot[kMaxAxes];
    for (int a = 0; a < q; ++a) {
        const int c = coords[a];
        slot[a] = c >= 3 ? path.extra_slot(c) : -1;
        if (c >= 0 && (c < 3 || slot[a] >= 0)) {
            twice = twice || ((seen >> c) & 1u);
            seen |= 1u << c;
        }
    }
    Segment::AngleCache angle;
    for (int i = 0; i < rows; ++i) {
        const double reference_arc = offsets[static_cast<std::size_t>(reference_segment[i])] + reference_s[i];
        const double target = reference_arc - lag_;
        int seg = hint_;
        double s = 0;
        const std::size_t h = static_cast<std::size_t>(hint_);
        if (offsets[h] <= target && target <= offsets[h + 1] && segments[h].length > 0) {
            // Path::locate's answer when the target lies on the hint's segment.
            s = std::clamp(target - offsets[h], 0.0, segments[h].length);
        } else {
            path.locate(target, hint_, seg, s);
            hint_ = seg;
        }
        lag[i] = reference_arc - (offsets[static_cast<std::size_t>(seg)] + s);
        Vector3 p, t;
        segments[static_cast<std::size_t>(seg)].point_tangent(s, p, t, &angle);
        double* pi = point + i * q;
        double* ti = tangent + i * q;
        bool renormalise = twice;
        for (int a = 0; a < q; ++a) {
            const int c = coords[a];
            if (c >= 0 && c < 3) {
                pi[a] = p[c];
                ti[a] = t[c];
            } else if (slot[a] >= 0) {
                pi[a] = path.extra(seg, slot[a], s);
                ti[a] = path.extra_rate(seg, slot[a]);
                renormalise = renormalise || ti[a] != 0.0;
            } else {
                pi[a] = fallback[i * q + a];
                ti[a] = 0.0;
            }
        }
        // As path_point_in_axes: renormalised only when the machine lacks a coordinate the
        // segment moves along, drives one with two axes, or an extra moves.
        for (int c = 0; c < 3; ++c) renormalise = renormalise || (!((seen >> c) & 1u) && t[c] != 0.0);
        if (renormalise) {
            AxisVector v = Eigen::Map<const AxisVector>(ti, q);
            normalise_tangent(v);
            for (int a = 0; a < q; ++a) ti[a] = v[a];
        }
    }
}

}  // namespace contourlab
