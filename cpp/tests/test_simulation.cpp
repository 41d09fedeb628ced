// The fixed-rate loop: P-loop ramp following error, divergence status, input checks.
#include <cmath>
#include <memory>
#include <vector>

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
