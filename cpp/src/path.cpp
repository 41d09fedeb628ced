#include "contourlab/path.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "contourlab/error.hpp"

namespace contourlab {

namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;
// In-plane distance (mm) under which an arc's end counts as its start: a full circle.
constexpr double kFullCircleTolerance = 1e-9;

// Arc length of a spiral-helical arc; r changes linearly with phi. Closed form when the
// radius is constant, otherwise 8-point Gauss-Legendre (the change is tiny: validated arcs
// differ in radius by at most 0.1 %).
double arc_length(double radius, double radius_change, double sweep, double rise) {
    const double theta = std::abs(sweep);
    if (radius_change == 0.0) return std::hypot(radius * theta, rise);
    static const double x[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363};
    static const double wt[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763};
    double total = 0;
    for (int i = 0; i < 4; ++i) {
        for (int sign = -1; sign <= 1; sign += 2) {
            const double f = 0.5 * (1.0 + sign * x[i]);  // fraction of the sweep
            const double r = radius + radius_change * f;
            const double speed = std::sqrt(r * r * theta * theta + radius_change * radius_change + rise * rise);
            total += wt[i] * speed;
        }
    }
    return 0.5 * total;
}

}  // namespace

Segment Segment::make_line(const Vector3& a, const Vector3& b) {
    Segment seg;
    seg.kind = SegmentKind::line;
    seg.start = a;
    seg.end = b;
    seg.length = (b - a).norm();
    if (seg.length > 0) seg.direction = (b - a) / seg.length;
    return seg;
}

Segment Segment::make_arc(const Vector3& a, const Vector3& b, const Vector3& c, int normal_axis, bool clockwise,
                          int extra_turns) {
    if (normal_axis < 0 || normal_axis > 2) throw Error("arc: normal axis must be 0 (X), 1 (Y) or 2 (Z)");
    if (extra_turns < 0) throw Error("arc: extra turns must not be negative");
    Segment seg;
    seg.kind = SegmentKind::arc;
    seg.start = a;
    seg.end = b;
    seg.normal = Vector3::Unit(normal_axis);
    seg.center = c;
    seg.center[normal_axis] = a[normal_axis];
    const Vector3 rs = a - seg.center;
    Vector3 re = b - seg.center;
    re[normal_axis] = 0;
    seg.radius = rs.norm();
    if (!(seg.radius > 0)) throw Error("arc: start point equals the centre (zero radius)");
    seg.radius_change = re.norm() - seg.radius;
    seg.u = rs / seg.radius;
    seg.w = seg.normal.cross(seg.u);
    seg.rise = b[normal_axis] - a[normal_axis];
    double sweep;
    if ((re - rs).norm() <= kFullCircleTolerance) {
        sweep = clockwise ? -kTwoPi : kTwoPi;
        seg.radius_change = 0;
    } else {
        const double angle = std::atan2(re.dot(seg.w), re.dot(seg.u));  // (-pi, pi]
        if (clockwise)
            sweep = angle < 0 ? angle : angle - kTwoPi;
        else
            sweep = angle > 0 ? angle : angle + kTwoPi;
    }
    sweep += (clockwise ? -kTwoPi : kTwoPi) * extra_turns;
    seg.sweep = sweep;
    seg.length = arc_length(seg.radius, seg.radius_change, seg.sweep, seg.rise);
    return seg;
}

Vector3 Segment::point(double s) const {
    if (length <= 0) return start;
    if (s <= 0) return start;
    if (s >= length) return end;
    if (kind == SegmentKind::line) return start + direction * s;
    const double f = s / length;
    const double phi = sweep * f;
    const double r = radius + radius_change * f;
    return center + r * (std::cos(phi) * u + std::sin(phi) * w) + normal * (rise * f);
}

Vector3 Segment::tangent(double s) const {
    if (length <= 0) return Vector3::Zero();
    if (kind == SegmentKind::line) return direction;
    const double f = std::clamp(s / length, 0.0, 1.0);
    const double phi = sweep * f;
    const double r = radius + radius_change * f;
    const Vector3 radial = std::cos(phi) * u + std::sin(phi) * w;
    const Vector3 across = -std::sin(phi) * u + std::cos(phi) * w;
    // A circular arc's tangent is the unit vector across (u and w are orthonormal), signed by
    // the sense of rotation: no square root on the foot estimator's path.
    if (radius_change == 0.0 && rise == 0.0) return sweep > 0 ? across : Vector3(-across);
    const Vector3 d = r * sweep * across + radius_change * radial + rise * normal;  // d point / d f
    return d.normalized();
}

void Segment::point_tangent(double s, Vector3& p, Vector3& t, AngleCache* cache) const {
    // The formulas of point() and tangent(), sharing the angle: the foot estimator asks
    // for both at every stage of every step.
    if (length <= 0) {
        p = start;
        t.setZero();
        return;
    }
    if (kind == SegmentKind::line) {
        p = s <= 0 ? start : s >= length ? end : Vector3(start + direction * s);
        t = direction;
        return;
    }
    const double f = std::clamp(s / length, 0.0, 1.0);
    const double phi = sweep * f;
    const double r = radius + radius_change * f;
    double c, sn;
    constexpr double kSmallAngle = 0.0625;  // rad: the series below is exact to 1e-21 under it
    constexpr int kMaxRotations = 32;
    const double delta = cache ? phi - cache->phi : 0.0;
    if (cache && cache->segment == this && std::abs(delta) < kSmallAngle && cache->steps < kMaxRotations) {
        // Taylor series to delta^9 and delta^10, in Horner form with multiplications only.
        const double d2 = delta * delta;
        const double sd =
            delta + delta * d2 * (-1.0 / 6 + d2 * (1.0 / 120 + d2 * (-1.0 / 5040 + d2 * (1.0 / 362880))));
        const double cd =
            1.0 + d2 * (-0.5 + d2 * (1.0 / 24 + d2 * (-1.0 / 720 + d2 * (1.0 / 40320 + d2 * (-1.0 / 3628800)))));
        c = cache->cos_phi * cd - cache->sin_phi * sd;
        sn = cache->sin_phi * cd + cache->cos_phi * sd;
        ++cache->steps;
    } else {
        c = std::cos(phi);
        sn = std::sin(phi);
        if (cache) {
            cache->segment = this;
            cache->steps = 0;
        }
    }
    if (cache) {
        cache->phi = phi;
        cache->cos_phi = c;
        cache->sin_phi = sn;
    }
    const Vector3 radial = c * u + sn * w;
    const Vector3 across = -sn * u + c * w;
    if (radius_change == 0.0 && rise == 0.0)
        t = sweep > 0 ? across : Vector3(-across);
    else
        t = (r * sweep * across + radius_change * radial + rise * normal).normalized();
    if (s <= 0)
        p = start;
    else if (s >= length)
        p = end;
    else
        p = center + r * radial + normal * (rise * f);
}

double Segment::closest(const Vector3& p, double s_hint) const {
    if (length <= 0) return 0;
    if (kind == SegmentKind::line) return std::clamp((p - start).dot(direction), 0.0, length);
    // Angle of p's projection in the plane, unwrapped to the turn nearest the hint.
    const Vector3 d = p - center;
    const double alpha = std::atan2(d.dot(w), d.dot(u));
    const double phi_hint = sweep * std::clamp(s_hint / length, 0.0, 1.0);
    double phi = alpha + kTwoPi * std::round((phi_hint - alpha) / kTwoPi);
    const double lo = std::min(0.0, sweep), hi = std::max(0.0, sweep);
    phi = std::clamp(phi, lo, hi);
    if (rise != 0.0 || radius_change != 0.0) {
        // Newton on the squared distance as a function of phi, from the planar answer.
        const double h = d.dot(normal);
        for (int it = 0; it < 8; ++it) {
            const double f = phi / sweep;
            const double r = radius + radius_change * f;
            const double dr = radius_change / sweep;   // dr/dphi
            const double dz = rise / sweep;            // dz/dphi
            const double c = std::cos(phi), sn = std::sin(phi);
            const double px = d.dot(u), py = d.dot(w);
            // g(phi) = (r c - px)^2 + (r sn - py)^2 + (z - h)^2, z = rise f
            const double ex = r * c - px, ey = r * sn - py, ez = rise * f - h;
            const double dex = dr * c - r * sn, dey = dr * sn + r * c;
            const double ddex = -2 * dr * sn - r * c, ddey = 2 * dr * c - r * sn;
            const double g1 = 2 * (ex * dex + ey * dey + ez * dz);
            double g2 = 2 * (dex * dex + ex * ddex + dey * dey + ey * ddey + dz * dz);
            if (!(g2 > 0)) g2 = 2 * (dex * dex + dey * dey + dz * dz);
            const double step = g1 / g2;
            phi = std::clamp(phi - step, lo, hi);
            if (std::abs(step) < 1e-15) break;
        }
    }
    return std::clamp(phi / sweep * length, 0.0, length);
}

Path::Path(std::vector<Segment> segments) : segments_(std::move(segments)) {
    cumulative_.resize(segments_.size() + 1);
    cumulative_[0] = 0;
    for (std::size_t i = 0; i < segments_.size(); ++i) cumulative_[i + 1] = cumulative_[i] + segments_[i].length;
}

FootPoint Path::nearest(const Vector3& p, int hint_segment, double hint_s, double window_mm) const {
    FootPoint best;
    if (segments_.empty()) {
        best.point = Vector3::Zero();
        best.distance = p.norm();
        return best;
    }
    const int n = size();
    hint_segment = std::clamp(hint_segment, 0, n - 1);
    auto consider = [&](int i, double s_hint) {
        const Segment& seg = segments_[static_cast<std::size_t>(i)];
        // Every point of the segment is within its length of its start, so a segment whose
        // start is farther than best + length cannot win: skip its search (and its arc's
        // trigonometry). The margin keeps rounding from ever skipping a winner.
        const double reach = best.distance + seg.length;
        if ((p - seg.start).squaredNorm() > reach * reach * (1.0 + 1e-9) + 1e-18) return;
        const double s = seg.closest(p, s_hint);
        const Vector3 q = seg.point(s);
        const double dist = (q - p).norm();
        if (dist < best.distance) {
            best.segment = i;
            best.s = s;
            best.point = q;
            best.distance = dist;
        }
    };
    best.distance = std::numeric_limits<double>::infinity();
    consider(hint_segment, hint_s);
    // Walk forward, then backward, while the path walked is shorter than what could still
    // come closer than the best so far.
    const Segment& hint = segments_[static_cast<std::size_t>(hint_segment)];
    double walked = hint.length - std::clamp(hint_s, 0.0, hint.length);
    for (int i = hint_segment + 1; i < n && walked <= best.distance + window_mm; ++i) {
        consider(i, 0.0);
        walked += segments_[static_cast<std::size_t>(i)].length;
    }
    walked = std::clamp(hint_s, 0.0, hint.length);
    for (int i = hint_segment - 1; i >= 0 && walked <= best.distance + window_mm; --i) {
        consider(i, segments_[static_cast<std::size_t>(i)].length);
        walked += segments_[static_cast<std::size_t>(i)].length;
    }
    return best;
}

void Path::locate(double arc_mm, int hint_segment, int& segment, double& s) const {
    segment = 0;
    s = 0;
    const int n = size();
    if (n == 0) return;
    arc_mm = std::clamp(arc_mm, 0.0, length());
    int i = std::clamp(hint_segment, 0, n - 1);
    while (i > 0 && arc_mm < cumulative_[static_cast<std::size_t>(i)]) --i;
    while (i < n - 1 && arc_mm > cumulative_[static_cast<std::size_t>(i) + 1]) ++i;
    if (segments_[static_cast<std::size_t>(i)].length <= 0) {
        int j = i;
        while (j < n - 1 && segments_[static_cast<std::size_t>(j)].length <= 0 &&
               cumulative_[static_cast<std::size_t>(j) + 1] <= arc_mm)
            ++j;
        if (segments_[static_cast<std::size_t>(j)].length <= 0) {
            j = i;
            while (j > 0 && segments_[static_cast<std::size_t>(j)].length <= 0 &&
                   cumulative_[static_cast<std::size_t>(j)] >= arc_mm)
                --j;
        }
        if (segments_[static_cast<std::size_t>(j)].length > 0) i = j;
    }
    segment = i;
    const Segment& seg = segments_[static_cast<std::size_t>(i)];
    s = std::clamp(arc_mm - cumulative_[static_cast<std::size_t>(i)], 0.0, seg.length);
}

FootPoint Path::track(const Vector3& p, const FootPoint& previous, int reference_segment, double reference_arc,
                      double window_mm) const {
    constexpr double kTieMm = 1e-9;
    FootPoint foot = nearest(p, previous.segment, previous.s, window_mm);
    if (reference_segment != foot.segment && !segments_.empty()) {
        const FootPoint seeded = nearest(p, reference_segment, reference_arc, window_mm);
        const bool later = seeded.segment > foot.segment || (seeded.segment == foot.segment && seeded.s > foot.s);
        if (seeded.distance < foot.distance || (later && seeded.distance <= foot.distance + kTieMm)) foot = seeded;
    }
    return foot;
}

}  // namespace contourlab
