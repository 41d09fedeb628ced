// Path geometry: points, tangents, lengths and nearest points against closed forms and brute force.
#include <cmath>
#include <limits>
#include <vector>

#include "check.hpp"
#include "contourlab/contourlab.hpp"

using namespace contourlab;

namespace {
constexpr double kPi = 3.14159265358979323846;

double brute_force_distance(const Segment& seg, const Vector3& p) {
    double best = std::numeric_limits<double>::infinity();
    const int n = 200000;
    for (int i = 0; i <= n; ++i) best = std::min(best, (seg.point(seg.length * i / n) - p).norm());
    return best;
}
}  // namespace

TEST_CASE("line points, tangent and nearest point") {
    const Segment l = Segment::make_line(Vector3(1, 2, 3), Vector3(4, 6, 3));
    CHECK_NEAR(l.length, 5.0, 1e-15);
    CHECK_NEAR((l.point(2.5) - Vector3(2.5, 4, 3)).norm(), 0.0, 1e-15);
    CHECK_NEAR((l.tangent(1.0) - Vector3(0.6, 0.8, 0)).norm(), 0.0, 1e-15);
    CHECK_NEAR(l.closest(Vector3(1 + 0.6 * 2 - 0.8, 2 + 0.8 * 2 + 0.6, 7), 0), 2.0, 1e-12);
    CHECK_NEAR(l.closest(Vector3(-10, -10, 0), 3.0), 0.0, 0.0);
}

TEST_CASE("G17 counter-clockwise quarter arc") {
    const Segment a = Segment::make_arc(Vector3(10, 0, 0), Vector3(0, 10, 0), Vector3(0, 0, 0), 2, false, 0);
    CHECK_NEAR(a.sweep, kPi / 2, 1e-15);
    CHECK_NEAR(a.length, 10 * kPi / 2, 1e-12);
    const Vector3 mid = a.point(a.length / 2);
    CHECK_NEAR(mid.x(), 10 / std::sqrt(2.0), 1e-12);
    CHECK_NEAR(mid.y(), 10 / std::sqrt(2.0), 1e-12);
    CHECK_NEAR((a.tangent(0) - Vector3(0, 1, 0)).norm(), 0.0, 1e-15);
    CHECK_NEAR((a.point(a.length) - Vector3(0, 10, 0)).norm(), 0.0, 0.0);
}

TEST_CASE("clockwise arc goes the long way when asked") {
    // From (10,0) to (0,10) clockwise about the origin: three quarters of a turn.
    const Segment a = Segment::make_arc(Vector3(10, 0, 0), Vector3(0, 10, 0), Vector3(0, 0, 0), 2, true, 0);
    CHECK_NEAR(a.sweep, -1.5 * kPi, 1e-14);
    CHECK_NEAR(a.point(a.length / 3).y(), -10.0, 1e-12);  // passes through (0, -10)
}

TEST_CASE("full circle and extra turns") {
    const Segment c = Segment::make_arc(Vector3(5, 0, 1), Vector3(5, 0, 1), Vector3(0, 0, 1), 2, false, 2);
    CHECK_NEAR(c.sweep, 3 * 2 * kPi, 1e-13);
    CHECK_NEAR(c.length, 3 * 2 * kPi * 5, 1e-11);
}

TEST_CASE("helix in G18 and G19 follows the right-hand rule") {
    // G18: normal +Y; counter-clockwise about +Y turns Z into X.
    const Segment h = Segment::make_arc(Vector3(0, 0, 4), Vector3(4, 3, 0), Vector3(0, 0, 0), 1, false, 0);
    CHECK_NEAR(h.sweep, kPi / 2, 1e-14);
    CHECK_NEAR(h.rise, 3.0, 1e-15);
    CHECK_NEAR(h.length, std::hypot(4 * kPi / 2, 3.0), 1e-12);
    const Vector3 mid = h.point(h.length / 2);
    CHECK_NEAR(mid.y(), 1.5, 1e-12);
    CHECK_NEAR(mid.x(), 4 / std::sqrt(2.0), 1e-12);
    const Segment g19 = Segment::make_arc(Vector3(0, 2, 0), Vector3(0, 0, 2), Vector3(0, 0, 0), 0, false, 0);
    CHECK_NEAR(g19.sweep, kPi / 2, 1e-14);  // about +X, Y turns into Z
}

TEST_CASE("nearest point on arcs and helices equals brute force") {
    const Segment h = Segment::make_arc(Vector3(10, 0, 0), Vector3(0, -10, 5), Vector3(0, 0, 0), 2, false, 1);
    const Vector3 probes[] = {Vector3(7, 7, 2), Vector3(-3, 12, 1), Vector3(0, -9, 4.5), Vector3(11, 1, -1)};
    for (const Vector3& p : probes) {
        // The global nearest over a 1.75-turn helix: try hints spread over the segment.
        double best = std::numeric_limits<double>::infinity();
        for (int i = 0; i <= 16; ++i) {
            const double s = h.closest(p, h.length * i / 16);
            best = std::min(best, (h.point(s) - p).norm());
        }
        CHECK_NEAR(best, brute_force_distance(h, p), 1e-6);
    }
}

TEST_CASE("path nearest walks across short segments") {
    std::vector<Segment> segs;
    Vector3 prev(0, 0, 0);
    for (int i = 1; i <= 1000; ++i) {  // a polygon approximating a circle of radius 20 by chords
        const double a = 2 * kPi * i / 1000;
        const Vector3 next(20 * std::sin(a), 20 - 20 * std::cos(a), 0);
        segs.push_back(Segment::make_line(prev, next));
        prev = next;
    }
    const Path path(segs);
    CHECK_NEAR(path.length(), 1000 * 2 * 20 * std::sin(kPi / 1000), 1e-9);
    // A point 0.5 mm inside the circle a quarter of the way round, found from a hint 2 mm behind.
    const Vector3 p(20 - 0.5, 20, 0);
    const FootPoint f = path.nearest(p, 240, 0.0);
    CHECK(f.segment == 249 || f.segment == 250);
    CHECK_NEAR(f.distance, 0.5, 2e-4);
}

TEST_CASE("arc construction rejects a zero radius") {
    CHECK_THROWS(Segment::make_arc(Vector3(0, 0, 0), Vector3(1, 0, 0), Vector3(0, 0, 0), 2, false, 0));
    CHECK_THROWS(Segment::make_arc(Vector3(1, 0, 0), Vector3(1, 0, 0), Vector3(0, 0, 0), 3, false, 0));
}

TEST_CASE("tracking the foot point across a path that doubles back") {
    // Out along X, back along the same line, then a full circle: the tool on the way back is as
    // near the outward pass as the return pass.
    const Path path({Segment::make_line(Vector3(0, 0, 0), Vector3(30, 0, 0)),
                     Segment::make_line(Vector3(30, 0, 0), Vector3(20, 0, 0)),
                     Segment::make_arc(Vector3(20, 0, 0), Vector3(20, 0, 0), Vector3(0, 0, 0), 2, false, 0)});
    FootPoint foot;
    foot.segment = 0;
    // Follow a point moving with the reference, 1 mm behind it, down to the arc.
    for (int k = 0; k <= 400; ++k) {
        const double s = 0.1 * k;  // reference arc length from the start, mm
        const int seg = s < 30 ? 0 : (s < 40 ? 1 : 2);
        const double arc = seg == 0 ? s : (seg == 1 ? s - 30 : s - 40);
        const double behind = std::max(0.0, s - 1.0);
        const int tseg = behind < 30 ? 0 : (behind < 40 ? 1 : 2);
        const double tarc = tseg == 0 ? behind : (tseg == 1 ? behind - 30 : behind - 40);
        const Vector3 tool = path.point(tseg, tarc) + Vector3(0, 0, 0.01);
        foot = path.track(tool, foot, seg, arc);
        CHECK_NEAR(foot.distance, 0.01, 1e-9);
        if (behind > 41) CHECK(foot.segment == 2);
    }
}

TEST_CASE("spiral arc length equals the closed form") {
    // Start radius 10, end radius 10.5 (a 5 % change, far beyond what validation lets through,
    // so the quadrature is really exercised): r = r0 + dr f over a sweep theta, planar.
    const Segment a = Segment::make_arc(Vector3(10, 0, 0), Vector3(-10.5, 0, 0), Vector3(0, 0, 0), 2, false, 0);
    const double r0 = 10, dr = 0.5, theta = kPi;
    auto primitive = [&](double u) {  // integral of sqrt(theta^2 u^2 + dr^2) du
        const double root = std::sqrt(theta * theta * u * u + dr * dr);
        return 0.5 * u * root + dr * dr / (2 * theta) * std::asinh(theta * u / dr);
    };
    const double exact = (primitive(r0 + dr) - primitive(r0)) / dr;
    CHECK_NEAR(a.length, exact, 1e-12 * exact);
    CHECK_NEAR((a.point(a.length) - Vector3(-10.5, 0, 0)).norm(), 0.0, 0.0);
}
