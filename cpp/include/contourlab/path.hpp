#pragma once
/// @file path.hpp
/// The exact programmed path: straight lines and circular, helical (and, where a program's
/// start and end radii differ slightly, spiral) arcs in machine XYZ, with arc-length
/// parametrisation and a local nearest-point search.

#include <cstdint>
#include <vector>

#include "contourlab/types.hpp"

namespace contourlab {

/// Kind of one path segment.
enum class SegmentKind : std::uint8_t { line = 0, arc = 1 };

/// One segment of the path, parametrised by arc length s in [0, length] (mm).
struct Segment {
    SegmentKind kind = SegmentKind::line;
    Vector3 start = Vector3::Zero();  ///< mm
    Vector3 end = Vector3::Zero();    ///< mm
    double length = 0;                ///< mm
    Vector3 direction = Vector3::Zero();  ///< line: unit direction (zero for a zero-length line)
    // Arc: point(phi) = center + r(phi) (cos phi u + sin phi w) + normal * rise * phi / sweep,
    // with phi = sweep * s / length and r(phi) = radius + radius_change * phi / sweep.
    Vector3 center = Vector3::Zero();  ///< arc centre in the start's plane, mm
    Vector3 u = Vector3::Zero();       ///< unit vector from the centre to the start
    Vector3 w = Vector3::Zero();       ///< normal x u
    Vector3 normal = Vector3::Zero();  ///< unit plane normal; positive sweep is counter-clockwise about it
    double radius = 0;                 ///< start radius, mm
    double radius_change = 0;          ///< end radius minus start radius, mm
    double sweep = 0;                  ///< signed swept angle, rad (negative: clockwise)
    double rise = 0;                   ///< displacement along the normal, mm

    /// A straight line from a to b (mm).
    static Segment make_line(const Vector3& a, const Vector3& b);
    /// A circular/helical arc from a to b about centre c (mm; c's normal coordinate is taken
    /// from a), normal along axis normal_axis (0 X, 1 Y, 2 Z), clockwise or not, with
    /// extra_turns full turns added. A start equal to the end in the plane is a full circle.
    /// @throws Error for a zero start radius or a bad axis
    static Segment make_arc(const Vector3& a, const Vector3& b, const Vector3& c, int normal_axis,
                            bool clockwise, int extra_turns);

    /// Point at arc length s (mm), s clamped to [0, length].
    Vector3 point(double s) const;
    /// Unit tangent at arc length s; zero for a zero-length segment.
    Vector3 tangent(double s) const;
    /// The angle of the last point_tangent() on an arc, for stepping along it.
    struct AngleCache {
        const Segment* segment = nullptr;
        double phi = 0, cos_phi = 1, sin_phi = 0;  ///< rad
        int steps = 0;                             ///< rotations since the last exact sine and cosine
    };
    /// point(s) and tangent(s) at once (an arc's sine and cosine computed once). With a cache,
    /// a point on the same arc less than 1/16 rad from the cached one is reached by rotating the
    /// cached angle (a short series for the small angle's sine and cosine, exact to rounding),
    /// and every 32nd by the library's sine and cosine again, which bounds the rounding drift.
    void point_tangent(double s, Vector3& point, Vector3& tangent, AngleCache* cache = nullptr) const;
    /// Arc length of the point of this segment nearest to p, searched locally from s_hint
    /// (on a multi-turn arc, the turn nearest the hint wins).
    double closest(const Vector3& p, double s_hint) const;
};

/// Where a point's nearest path point is: segment index, arc length within it (mm), the point
/// itself (mm) and the distance to it (mm).
struct FootPoint {
    int segment = 0;
    double s = 0;
    Vector3 point = Vector3::Zero();
    double distance = 0;
};

/// The whole programmed path, one segment per program block (zero-length for dwells and stops).
class Path {
public:
    Path() = default;
    explicit Path(std::vector<Segment> segments);

    int size() const { return static_cast<int>(segments_.size()); }
    const Segment& segment(int i) const { return segments_.at(static_cast<std::size_t>(i)); }
    const std::vector<Segment>& segments() const { return segments_; }
    /// Total length, mm.
    double length() const { return cumulative_.empty() ? 0.0 : cumulative_.back(); }
    /// Arc length from the path start to the start of segment i, mm.
    double offset(int i) const { return cumulative_.at(static_cast<std::size_t>(i)); }
    /// Arc lengths from the path start to the start of every segment and to the end
    /// (size() + 1 entries), mm.
    const std::vector<double>& offsets() const { return cumulative_; }

    Vector3 point(int segment, double s) const { return segments_[static_cast<std::size_t>(segment)].point(s); }
    Vector3 tangent(int segment, double s) const { return segments_[static_cast<std::size_t>(segment)].tangent(s); }

    /// Nearest path point to p, searched locally around a previous foot point (hint_segment,
    /// hint_s): forward and backward along the path for as long as the path length walked
    /// stays under the best distance found plus window_mm.
    FootPoint nearest(const Vector3& p, int hint_segment, double hint_s, double window_mm = 2.0) const;

    /// Follow a moving point's foot point from one control step to the next: nearest() from
    /// the previous foot point, and again from where the reference is (reference_segment,
    /// reference_arc) when that is another segment. Where the path doubles back over itself
    /// the first search alone would keep the foot on the earlier pass; the reference's seed
    /// wins when it is closer, or as close (within 1e-9 mm) and later along the path.
    FootPoint track(const Vector3& p, const FootPoint& previous, int reference_segment, double reference_arc,
                    double window_mm = 2.0) const;

    /// The segment and arc length within it (mm) of the point at arc length arc_mm from the
    /// path start (clamped to [0, length()]), searched by walking from hint_segment. Where
    /// zero-length segments (dwells, stops) share that arc length, a segment with length wins,
    /// so that the location has a tangent.
    void locate(double arc_mm, int hint_segment, int& segment, double& s) const;

private:
    std::vector<Segment> segments_;
    std::vector<double> cumulative_;  // size() + 1 entries
};

}  // namespace contourlab
