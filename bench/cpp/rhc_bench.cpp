// The production RHC step (contourlab::RhcController) against the straightforward
// fixed-size Eigen recursion (rhc_straightforward.hpp), timed in one process on the same
// moving windows along a circle, interleaved repeat by repeat so that the machine's noise
// hits both alike. Prints one JSON object: medians in microseconds per step and ratios.
//
// Usage: rhc_bench [--repeats K] [--steps STEPS] [--only CASE]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <contourlab/contourlab.hpp>

#include "rhc_straightforward.hpp"

namespace cl = contourlab;
using Clock = std::chrono::steady_clock;

namespace {

// The paper's drives, the axes made slightly different so that no symmetry helps.
cl::MachineModel bench_machine(int q) {
    cl::MachineModel m;
    for (int i = 0; i < q; ++i) {
        cl::AxisConfig a;
        a.name = "XYZABC"[i];
        a.path_coordinate = i < 3 ? i : -1;
        const double f = 1.0 + 0.1 * i;
        a.design.tau = 0.0003 * f;
        a.design.kv = 75.0 * f;
        a.kp = 0.5;
        m.axes.push_back(a);
    }
    return m;
}

// Windows sliding along a path at 500 mm/s, the axes lagging 3 steps behind and 20 um off
// it. helix: radius 50 mm in X-Y, Z and the axes past it ramping (every axis moves);
// planar: the same circle with Z standing (a contour on a three-axis mill); line: a straight
// line (the production controller may reuse its Riccati factors).
enum class Shape { helix, planar, line };
struct Track {
    int q = 0;
    long steps = 0;
    cl::RowMatrix reference, tangent;
    std::vector<cl::AxisVector> position, velocity;
};

Track make_track(int q, int horizon, long steps, Shape shape) {
    Track tr;
    tr.q = q;
    tr.steps = steps;
    const long rows = steps + horizon + 1;
    tr.reference.resize(rows, q);
    tr.tangent.resize(rows, q);
    const double r = 50.0, v = 500.0, ts = 1e-3, w = v / r;
    auto sample = [&](double t, double* p, double* d) {
        for (int a = 0; a < q; ++a) {
            if (shape == Shape::line) {
                const double dir = 1.0 / std::sqrt(static_cast<double>(q)) * (a % 2 ? -1.0 : 1.0);
                p[a] = v * t * dir;
                d[a] = dir;
            } else if (a == 0) {
                p[a] = r * std::cos(w * t);
                d[a] = -std::sin(w * t);
            } else if (a == 1) {
                p[a] = r * std::sin(w * t);
                d[a] = std::cos(w * t);
            } else if (shape == Shape::planar) {
                p[a] = 5.0;
                d[a] = 0.0;
            } else {
                p[a] = 0.01 * v * t;
                d[a] = 0.01;
            }
        }
        double n = 0;
        for (int a = 0; a < q; ++a) n += d[a] * d[a];
        for (int a = 0; a < q; ++a) d[a] /= std::sqrt(n);
    };
    for (long k = 0; k < rows; ++k) sample(k * ts, &tr.reference(k, 0), &tr.tangent(k, 0));
    for (long k = 0; k < steps; ++k) {
        cl::AxisVector p(q), d(q);
        sample((k - 3) * ts, p.data(), d.data());
        for (int a = 0; a < q; ++a) p[a] += 0.02 * (a == 0 ? 1.0 : -0.5);
        tr.position.push_back(p);
        tr.velocity.push_back(v * d);
    }
    return tr;
}

cl::ControlContext context(const Track& tr, long k, int horizon) {
    cl::ControlContext ctx;
    ctx.k = k;
    ctx.position = &tr.position[static_cast<std::size_t>(k)];
    ctx.velocity = &tr.velocity[static_cast<std::size_t>(k)];
    ctx.reference = tr.reference.data() + k * tr.q;
    ctx.tangent = tr.tangent.data() + k * tr.q;
    ctx.rows = horizon + 1;
    return ctx;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct CaseResult {
    double production_us = 0, straightforward_us = 0, max_rel_diff = 0;
};

template <int Q>
CaseResult run_case(int horizon, long steps, int repeats, Shape shape) {
    const cl::MachineModel machine = bench_machine(Q);
    cl::RhcSettings st;
    st.horizon = horizon;
    st.estimator = cl::ContourEstimator::reference;
    cl::RhcController production(st);
    production.reset(machine);
    contourlab_bench::StraightforwardRhc<Q> yardstick(st, machine);
    const Track tr = make_track(Q, horizon, steps, shape);

    CaseResult res;
    // Agreement first (and a warm-up): the two must compute the same u.
    cl::AxisVector u = cl::AxisVector::Zero(Q);
    typename contourlab_bench::StraightforwardRhc<Q>::VecQ uy;
    for (long k = 0; k < steps; ++k) {
        const cl::ControlContext ctx = context(tr, k, horizon);
        production.compute(ctx, u);
        yardstick.compute(ctx, uy);
        const double rel = (u - uy).norm() / std::max(uy.norm(), 1e-12);
        res.max_rel_diff = std::max(res.max_rel_diff, rel);
    }
    std::vector<double> tp, ty;
    volatile double sink = 0;
    for (int rep = 0; rep < repeats; ++rep) {
        auto t0 = Clock::now();
        for (long k = 0; k < steps; ++k) {
            production.compute(context(tr, k, horizon), u);
            sink = sink + u[0];
        }
        auto t1 = Clock::now();
        for (long k = 0; k < steps; ++k) {
            yardstick.compute(context(tr, k, horizon), uy);
            sink = sink + uy[0];
        }
        auto t2 = Clock::now();
        tp.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count() / steps);
        ty.push_back(std::chrono::duration<double, std::micro>(t2 - t1).count() / steps);
    }
    res.production_us = median(tp);
    res.straightforward_us = median(ty);
    return res;
}

}  // namespace

int main(int argc, char** argv) {
    int repeats = 15;
    long steps = 2000;
    const char* only = nullptr;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc)
            repeats = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--steps") && i + 1 < argc)
            steps = std::atol(argv[++i]);
        else if (!std::strcmp(argv[i], "--only") && i + 1 < argc)
            only = argv[++i];
        else {
            std::fprintf(stderr, "usage: rhc_bench [--repeats K] [--steps STEPS] [--only CASE]\n");
            return 2;
        }
    }
    struct Case {
        const char* key;
        int q, horizon;
        Shape shape;
    };
    const Case cases[] = {{"q2_n20", 2, 20, Shape::helix},       {"q2_n50", 2, 50, Shape::helix},
                          {"q3_n20", 3, 20, Shape::helix},       {"q6_n20", 6, 20, Shape::helix},
                          {"q3_n20_planar", 3, 20, Shape::planar}, {"q2_n20_line", 2, 20, Shape::line},
                          {"q3_n20_line", 3, 20, Shape::line}};
    std::printf("{\n  \"repeats\": %d,\n  \"steps\": %ld,\n  \"cases\": {\n", repeats, steps);
    bool first = true;
    for (const Case& c : cases) {
        if (only && std::strcmp(only, c.key) != 0) continue;
        CaseResult r;
        if (c.q == 2) r = run_case<2>(c.horizon, steps, repeats, c.shape);
        if (c.q == 3) r = run_case<3>(c.horizon, steps, repeats, c.shape);
        if (c.q == 6) r = run_case<6>(c.horizon, steps, repeats, c.shape);
        std::printf("%s    \"%s\": {\"production_us\": %.4f, \"straightforward_us\": %.4f, \"ratio\": %.3f, "
                    "\"max_rel_diff\": %.3e}",
                    first ? "" : ",\n", c.key, r.production_us, r.straightforward_us,
                    r.straightforward_us / r.production_us, r.max_rel_diff);
        first = false;
    }
    std::printf("\n  }\n}\n");
    return 0;
}
