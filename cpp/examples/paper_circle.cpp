// Embedding example: the paper's circle (R = 50 mm at 30 m/min) on the paper's X-Y table,
// simulated with independent P control and with the receding-horizon LQ contouring
// controller on top of the same P loops, printing the steady maximum contour error of each.
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include <contourlab/contourlab.hpp>

namespace cl = contourlab;

int main() {
    // The machine: two axes with the paper's drives (the AxisConfig defaults: wn 6389.5 rad/s,
    // zeta 0.5731, kv 75 (mm/s)/V, design tau 0.3 ms, Kp 0.5 V/mm), Ts 1 ms, RK4 at 0.2 ms.
    cl::MachineModel machine;
    for (int i = 0; i < 2; ++i) {
        cl::AxisConfig axis;
        axis.name = static_cast<char>('X' + i);
        axis.path_coordinate = i;
        machine.axes.push_back(axis);
    }

    // The exact path: a full counter-clockwise circle about the origin starting at (50, 0).
    const double radius = 50.0, speed = 500.0;  // mm, mm/s
    auto path = std::make_shared<cl::Path>(std::vector<cl::Segment>{
        cl::Segment::make_arc({radius, 0, 0}, {radius, 0, 0}, {0, 0, 0}, 2, false, 0)});

    // Axis commands sampled at Ts: full feed from the first sample, as in the paper. The
    // controller looks rhc.horizon samples ahead; past the end the reference holds still.
    const long steps = static_cast<long>(std::lround(path->length() / speed / machine.ts));
    const long n = steps + cl::RhcSettings{}.horizon;
    cl::RowMatrix reference(n, 2), tangent(n, 2);
    Eigen::VectorXi segment = Eigen::VectorXi::Zero(n);
    Eigen::VectorXd arc(n);
    for (long k = 0; k < n; ++k) {
        arc[k] = std::min(speed * machine.ts * k, path->length());
        const cl::Vector3 p = path->point(0, arc[k]);
        const cl::Vector3 t = k < steps ? path->tangent(0, arc[k]) : cl::Vector3::Zero();
        reference.row(k) << p.x(), p.y();
        tangent.row(k) << t.x(), t.y();
    }

    struct Entry {
        const char* label;
        std::shared_ptr<cl::Controller> controller;
    };
    cl::RhcSettings rhc;  // the project's defaults: N = 20, Q = S = 1000 1/mm^2, R = 1 1/V^2, foot estimator
    const Entry entries[] = {{"p", std::make_shared<cl::PController>()},
                             {"rhc", std::make_shared<cl::RhcController>(rhc)}};
    for (const Entry& e : entries) {
        cl::Simulation sim(machine, path, e.controller);
        cl::AxisVector start(2);
        start << radius, 0.0;
        sim.reset(start);
        std::vector<double> contour(static_cast<std::size_t>(n));
        cl::SimulationOutput out;
        out.contour_error = contour.data();
        const long run = steps;
        const cl::SimulationStatus status = sim.run(reference, tangent, segment, arc, run, out);
        if (status.diverged) {
            std::fprintf(stderr, "%s diverged at %.3f s: %s\n", e.label, status.time_s, status.reason.c_str());
            return 1;
        }
        double steady_max = 0;
        for (long k = run / 2; k < run; ++k) steady_max = std::max(steady_max, contour[static_cast<std::size_t>(k)]);
        std::printf("%-10s max contour error (second half) %.6f mm\n", e.label, steady_max);
    }
    return 0;
}
