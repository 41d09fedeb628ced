// The simulation's shortcuts agree with the plain computations they replace: the period map of
// a disturbance-free plant with its RK4 sub-steps, stepping an arc's angle with sine and cosine,
// the pruned nearest-point walk with an exhaustive search.
#include <cmath>
#include <random>
#include <vector>

#include "check.hpp"
#include "contourlab/contourlab.hpp"

using namespace contourlab;

TEST_CASE("period map equals the RK4 sub-steps it composes") {
    for (PlantOrder order : {PlantOrder::second, PlantOrder::first}) {
        AxisPlantParams m;
        m.order = order;
        PlantPeriodMap map;
        CHECK(period_map(m, 2e-4, 5, map));
        AxisPlantState a{1.0, 20.0, -3000.0}, b = a;
        for (int k = 0; k < 400; ++k) {
            const double vc = std::sin(0.03 * k) * 4.0;
            advance(map, a, vc);
            for (int j = 0; j < 5; ++j) rk4_step(m, b, vc, (5 * k + j) * 2e-4, 2e-4);
        }
        CHECK_NEAR(a.p, b.p, 1e-11 * (1 + std::abs(b.p)));
        CHECK_NEAR(a.v, b.v, 1e-10 * (1 + std::abs(b.v)));
        CHECK_NEAR(a.a, b.a, 1e-8 * (1 + std::abs(b.a)));
        // Viscous friction is linear in the velocity, held over each sub-step as rk4_step holds
        // it: the map still composes the sub-steps exactly.
        m.viscous_v_per_mm_s = 0.01;
        CHECK(period_map(m, 2e-4, 5, map));
        AxisPlantState c{1.0, 20.0, -3000.0}, d = c;
        for (int k = 0; k < 400; ++k) {
            const double vc = std::sin(0.03 * k) * 4.0;
            advance(map, c, vc);
            for (int j = 0; j < 5; ++j) rk4_step(m, d, vc, (5 * k + j) * 2e-4, 2e-4);
        }
        CHECK_NEAR(c.p, d.p, 1e-11 * (1 + std::abs(d.p)));
        CHECK_NEAR(c.v, d.v, 1e-10 * (1 + std::abs(d.v)));
        // Coulomb friction depends on the velocity's sign, a load on time: no map.
        m.coulomb_v = 0.05;
        CHECK(!period_map(m, 2e-4, 5, map));
        m.coulomb_v = 0;
        m.load_step_v = 0.1;
        CHECK(!period_map(m, 2e-4, 5, map));
    }
}

TEST_CASE("arc points reached by rotating the angle equal the direct ones") {
    const Segment helix = Segment::make_arc(Vector3(10, 0, 0), Vector3(10, 0, 3), Vector3(0, 0, 0), 2, false, 2);
    const Segment circle = Segment::make_arc(Vector3(5, 0, 1), Vector3(5, 0, 1), Vector3(0, 0, 1), 2, true, 0);
    for (const Segment* seg : {&helix, &circle}) {
        Segment::AngleCache cache;
        std::mt19937_64 rng(3);
        std::uniform_real_distribution<double> step(0.0, 0.6);
        for (double s = -0.5; s < seg->length + 1.0; s += step(rng)) {
            Vector3 p, t, p0, t0;
            seg->point_tangent(s, p, t, &cache);
            seg->point_tangent(s, p0, t0);
            CHECK((p - p0).norm() < 1e-12 * seg->radius);
            CHECK((t - t0).norm() < 1e-12);
            CHECK((p0 - seg->point(s)).norm() == 0.0);
            CHECK((t0 - seg->tangent(s)).norm() == 0.0);
        }
    }
}

TEST_CASE("nearest point of the pruned walk equals an exhaustive search") {
    // A wandering polyline of short moves with arcs between them, points near it.
    std::mt19937_64 rng(11);
    std::normal_distribution<double> g(0.0, 1.0);
    std::vector<Segment> segs;
    Vector3 at(0, 0, 0);
    double heading = 0;
    for (int i = 0; i < 400; ++i) {
        heading += 0.3 * g(rng);
        const Vector3 next = at + 0.3 * Vector3(std::cos(heading), std::sin(heading), 0.01 * g(rng));
        if (i % 25 == 24) {
            const Vector3 c = at + 0.5 * Vector3(-std::sin(heading), std::cos(heading), 0);
            segs.push_back(Segment::make_arc(at, Vector3(2 * c.x() - at.x(), 2 * c.y() - at.y(), at.z()), c, 2, false, 0));
        } else {
            segs.push_back(Segment::make_line(at, next));
        }
        at = segs.back().end;
    }
    const Path path(segs);
    int hint = 0;
    for (int k = 0; k < 300; ++k) {
        const int i = (k * 7) % path.size();
        const Vector3 p = path.point(i, 0.5 * path.segment(i).length) + 0.05 * Vector3(g(rng), g(rng), g(rng));
        hint = i;
        const FootPoint fp = path.nearest(p, hint, 0.0, 2.0);
        // Exhaustive over the segments the walk may reach (its window bounds them).
        double best = 1e300;
        for (int j = 0; j < path.size(); ++j) {
            const double d = (path.segment(j).point(path.segment(j).closest(p, 0.0)) - p).norm();
            if (std::abs(path.offset(j) - path.offset(i)) < 1.5) best = std::min(best, d);
        }
        CHECK(fp.distance <= best + 1e-12);
    }
}
