// The fixed-rate loop: P-loop ramp following error, divergence status, input checks.
#include <cmath>
#include <memory>
#include <vector>

#include <algorithm>
#include <limits>
#include <memory>

#include "check.hpp"
#include "contourlab/contourlab.hpp"

using namespace contourlab;

namespace {
MachineModel paper_axes(int q) {
    MachineModel m;
    for (int i = 0; i < q; ++i) {
        AxisConfig a;
        a.name = static_cast<char>('X' + i);
        a.path_coordinate = i;
        m.axes.push_back(a);
    }
    return m;
}
}  // namespace

TEST_CASE("P loop follows a ramp with error v / (Kp kv)") {
    const MachineModel machine = paper_axes(1);
    Simulation sim(machine, nullptr, nullptr);
    const long n = 1500;  // 56 closed-loop time constants: the start transient is gone
    const double v = 100.0;  // mm/s
    RowMatrix reference(n, 1), tangent = RowMatrix::Ones(n, 1);
    for (long k = 0; k < n; ++k) reference(k, 0) = v * k * machine.ts;
    Eigen::VectorXi segment = Eigen::VectorXi::Zero(n);
    Eigen::VectorXd arc = Eigen::VectorXd::Zero(n);
    std::vector<double> position(n);
    SimulationOutput out;
    out.position = position.data();
    const SimulationStatus status = sim.run(reference, tangent, segment, arc, n, out);
    CHECK(!status.diverged);
    CHECK(status.steps_done == n);
    CHECK_NEAR(reference(n - 1, 0) - position[n - 1], v / (0.5 * 75.0), 1e-9);
}

TEST_CASE("unstable command reports divergence with its step") {
    MachineModel machine = paper_axes(2);
    for (AxisConfig& a : machine.axes) a.kp = 2000.0;  // far beyond the sampled loop's stability
    Simulation sim(machine, nullptr, nullptr);
    const long n = 200;
    RowMatrix reference = RowMatrix::Constant(n, 2, 1.0), tangent = RowMatrix::Zero(n, 2);
    Eigen::VectorXi segment = Eigen::VectorXi::Zero(n);
    Eigen::VectorXd arc = Eigen::VectorXd::Zero(n);
    const SimulationStatus status = sim.run(reference, tangent, segment, arc, n, SimulationOutput{});
    CHECK(status.diverged);
    CHECK(status.step > 0 && status.step < n);
    CHECK(!status.reason.empty());
}

TEST_CASE("simulation checks its inputs") {
    CHECK_THROWS(Simulation(MachineModel{}, nullptr, nullptr));
    Simulation sim(paper_axes(2), nullptr, nullptr);
    RowMatrix wrong(10, 3), tangent(10, 3);
    Eigen::VectorXi segment = Eigen::VectorXi::Zero(10);
    Eigen::VectorXd arc = Eigen::VectorXd::Zero(10);
    CHECK_THROWS(sim.run(wrong, tangent, segment, arc, 10, SimulationOutput{}));
    RowMatrix ok(10, 2), t2(10, 2);
    CHECK_THROWS(sim.run(ok, t2, segment, arc, 11, SimulationOutput{}));
}

TEST_CASE("a following error past its speed-scaled limit stops the run on that axis") {
    // A ramp at 100 mm/s lags v / (Kp kv) = 2.67 mm under P. LinuxCNC's rule with FERROR
    // 2 mm at 200 mm/s and MIN_FERROR 0.5 mm allows max(0.5, 2 * 100 / 200) = 1 mm on the
    // moving axis: it faults there, not on the standing one.
    MachineModel machine = paper_axes(2);
    for (AxisConfig& a : machine.axes) {
        a.ferror_mm = 2.0;
        a.min_ferror_mm = 0.5;
        a.ferror_speed_mm_s = 200.0;
    }
    Simulation sim(machine, nullptr, nullptr);
    const long n = 500;
    const double v = 100.0;
    RowMatrix reference = RowMatrix::Zero(n, 2), tangent = RowMatrix::Zero(n, 2);
    for (long k = 0; k < n; ++k) reference(k, 1) = v * k * machine.ts;
    Eigen::VectorXi segment = Eigen::VectorXi::Zero(n);
    Eigen::VectorXd arc = Eigen::VectorXd::Zero(n);
    const SimulationStatus status = sim.run(reference, tangent, segment, arc, n, SimulationOutput{});
    CHECK(status.diverged);
    CHECK(status.fault == SimulationFault::following_error);
    CHECK(status.axis == 1);
    CHECK_NEAR(status.limit, 1.0, 1e-9);
    CHECK(status.value > 1.0 && status.value < 1.0 + v * machine.ts);  // the first step over it
    // The P loop's error at that step, e(t) = (v / K)(1 - exp(-K t)) for K = Kp kv, is past 1 mm
    // and was not a step earlier (a first-order estimate of the loop: within a step or two).
    const double K = 0.5 * 75.0, t_cross = -std::log(1.0 - 1.0 * K / v) / K;
    CHECK(std::abs(status.time_s - t_cross) < 3 * machine.ts);
    // Without the limit the same run goes to its end.
    for (AxisConfig& a : machine.axes) a.ferror_mm = 0;
    Simulation free_run(machine, nullptr, nullptr);
    CHECK(!free_run.run(reference, tangent, segment, arc, n, SimulationOutput{}).diverged);
}

TEST_CASE("corner errors: the distance from each vertex to the tool's path") {
    // A square's three corners under P at 100 mm/s: P rounds them off; each corner's error is
    // the least distance from the vertex to the polyline of the true positions, found here by
    // brute force over every step.
    MachineModel machine = paper_axes(2);
    const std::vector<Vector3> v{{0, 0, 0}, {20, 0, 0}, {20, 20, 0}, {0, 20, 0}, {0, 0, 0}};
    std::vector<Segment> segments;
    for (std::size_t i = 0; i + 1 < v.size(); ++i) segments.push_back(Segment::make_line(v[i], v[i + 1]));
    auto path = std::make_shared<const Path>(segments);
    Simulation sim(machine, path, nullptr);
    CHECK(sim.corners().size() == 3);
    const double speed = 100.0;
    const long moving = static_cast<long>(path->length() / (speed * machine.ts));
    const long n = moving + 400;
    RowMatrix reference(n, 2), tangent = RowMatrix::Zero(n, 2);
    Eigen::VectorXi segment(n);
    Eigen::VectorXd arc(n);
    for (long k = 0; k < n; ++k) {
        int seg;
        double s;
        path->locate(std::min(path->length(), speed * k * machine.ts), 0, seg, s);
        const Vector3 p = path->point(seg, s);
        reference.row(k) << p[0], p[1];
        segment[k] = seg;
        arc[k] = s;
    }
    std::vector<double> position(2 * n);
    SimulationOutput out;
    out.position = position.data();
    CHECK(!sim.run(reference, tangent, segment, arc, n, out).diverged);
    for (const CornerError& c : sim.corners()) {
        double best = std::numeric_limits<double>::infinity();
        for (long k = 1; k < n; ++k) {
            const Vector3 a(position[2 * (k - 1)], position[2 * (k - 1) + 1], 0), b(position[2 * k], position[2 * k + 1], 0);
            const Vector3 d = b - a;
            const double t = d.squaredNorm() > 0 ? std::clamp((c.vertex - a).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
            best = std::min(best, (a + t * d - c.vertex).norm());
        }
        CHECK_NEAR(c.error, best, 1e-12);
        CHECK(c.error > 0.1);  // P cuts the corners by more than a tenth of a millimetre here
    }
}
