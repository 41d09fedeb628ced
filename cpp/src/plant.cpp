#include "contourlab/plant.hpp"

#include <cmath>
#include <string>

#include "contourlab/error.hpp"

namespace contourlab {

namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;

struct Derivative {
    double dp, dv, da;
};

inline Derivative derivative(const AxisPlantParams& m, double v, double a, double input) {
    if (m.order == PlantOrder::second) {
        const double wn2 = m.wn * m.wn;
        return {v, a, m.kv * wn2 * input - 2.0 * m.zeta * m.wn * a - wn2 * v};
    }
    return {v, (m.kv * input - v) / m.tau, 0.0};
}

}  // namespace

double disturbance_v(const AxisPlantParams& m, const AxisPlantState& s, double t) {
    double d = m.viscous_v_per_mm_s * s.v;
    if (m.coulomb_v != 0 && s.v != 0) d += std::copysign(m.coulomb_v, s.v);
    if (m.load_step_v != 0 && t >= m.load_step_time_s) d += m.load_step_v;
    if (m.load_sine_v != 0) d += m.load_sine_v * std::sin(kTwoPi * m.load_sine_hz * t);
    return d;
}

void rk4_step(const AxisPlantParams& m, AxisPlantState& s, double vc, double t, double h) {
    const double input = vc - disturbance_v(m, s, t);
    const Derivative k1 = derivative(m, s.v, s.a, input);
    const Derivative k2 = derivative(m, s.v + 0.5 * h * k1.dv, s.a + 0.5 * h * k1.da, input);
    const Derivative k3 = derivative(m, s.v + 0.5 * h * k2.dv, s.a + 0.5 * h * k2.da, input);
    const Derivative k4 = derivative(m, s.v + h * k3.dv, s.a + h * k3.da, input);
    s.p += h / 6.0 * (k1.dp + 2.0 * k2.dp + 2.0 * k3.dp + k4.dp);
    s.v += h / 6.0 * (k1.dv + 2.0 * k2.dv + 2.0 * k3.dv + k4.dv);
    s.a += h / 6.0 * (k1.da + 2.0 * k2.da + 2.0 * k3.da + k4.da);
    if (m.order == PlantOrder::first) s.a = (m.kv * input - s.v) / m.tau;
}

bool period_map(const AxisPlantParams& m, double h, int substeps, PlantPeriodMap& map) {
    // Viscous friction, held over each sub-step as rk4_step holds it, keeps the step linear and
    // time-invariant; Coulomb friction (its sign) and the loads (their time) do not.
    if (m.coulomb_v != 0 || m.load_step_v != 0 || m.load_sine_v != 0) return false;
    // The map's columns are the responses to unit states and to a unit command.
    auto period = [&](AxisPlantState s, double vc) {
        for (int j = 0; j < substeps; ++j) rk4_step(m, s, vc, j * h, h);
        return s;
    };
    const AxisPlantState unit[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int c = 0; c < 3; ++c) {
        const AxisPlantState s = period(unit[c], 0.0);
        map.phi[0][c] = s.p;
        map.phi[1][c] = s.v;
        map.phi[2][c] = s.a;
    }
    const AxisPlantState g = period(AxisPlantState{}, 1.0);
    map.gamma[0] = g.p;
    map.gamma[1] = g.v;
    map.gamma[2] = g.a;
    return true;
}

void validate(const AxisPlantParams& m) {
    auto positive = [](double x, const char* field) {
        if (!(x > 0) || !std::isfinite(x))
            throw Error(std::string("plant: ") + field + " must be positive and finite, got " + std::to_string(x));
    };
    auto finite = [](double x, const char* field) {
        if (!std::isfinite(x)) throw Error(std::string("plant: ") + field + " must be finite");
    };
    positive(m.kv, "kv");
    if (m.order == PlantOrder::second) {
        positive(m.wn, "wn");
        positive(m.zeta, "zeta");
    } else if (m.order == PlantOrder::first) {
        positive(m.tau, "tau");
    } else {
        throw Error("plant: order must be 1 or 2");
    }
    finite(m.coulomb_v, "coulomb_v");
    if (m.coulomb_v < 0) throw Error("plant: coulomb_v must not be negative");
    finite(m.viscous_v_per_mm_s, "viscous_v_per_mm_s");
    finite(m.load_step_v, "load_step_v");
    finite(m.load_step_time_s, "load_step_time_s");
    finite(m.load_sine_v, "load_sine_v");
    finite(m.load_sine_hz, "load_sine_hz");
}

}  // namespace contourlab
