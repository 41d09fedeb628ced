// Design-model discretisation and the RK4 plant against closed forms.
#include <cmath>

#include "check.hpp"
#include "contourlab/contourlab.hpp"

using namespace contourlab;

TEST_CASE("discretise matches the closed form and its series") {
    const DiscreteAxisModel d = discretise(DesignModel{0.0003, 75.0}, 1e-3);
    const double a = std::exp(-1e-3 / 0.0003);
    CHECK_NEAR(d.a, a, 1e-15);
    CHECK_NEAR(d.pv, 0.0003 * (1 - a), 1e-18);
    CHECK_NEAR(d.bv, 75.0 * (1 - a), 1e-12);
    CHECK_NEAR(d.bp, 75.0 * (1e-3 - 0.0003 * (1 - a)), 1e-15);
    // ts << tau: the ZOH gains tend to kv ts^2 / (2 tau) and kv ts / tau.
    const DiscreteAxisModel s = discretise(DesignModel{1.0, 2.0}, 1e-6);
    CHECK_NEAR(s.bp / (2.0 * 1e-12 / 2.0), 1.0, 1e-6);
    CHECK_NEAR(s.bv / (2.0 * 1e-6), 1.0, 1e-6);
    CHECK_THROWS(discretise(DesignModel{0.0, 75.0}, 1e-3));
    CHECK_THROWS(discretise(DesignModel{0.001, 75.0}, -1.0));
}

TEST_CASE("RK4 first-order plant follows the exponential") {
    AxisPlantParams m;
    m.order = PlantOrder::first;
    m.tau = 0.002;
    m.kv = 10.0;
    AxisPlantState s;
    for (int i = 0; i < 100; ++i) rk4_step(m, s, 1.5, i * 1e-5, 1e-5);
    const double t = 1e-3;
    CHECK_NEAR(s.v, 15.0 * (1 - std::exp(-t / m.tau)), 1e-9);
    CHECK_NEAR(s.p, 15.0 * (t - m.tau * (1 - std::exp(-t / m.tau))), 1e-12);
}

TEST_CASE("second-order plant settles at kv Vc") {
    AxisPlantParams m;  // the paper's drive
    AxisPlantState s;
    for (int i = 0; i < 200; ++i) rk4_step(m, s, 2.0, i * 2e-4, 2e-4);
    CHECK_NEAR(s.v, 150.0, 1e-6);
    CHECK_NEAR(s.a, 0.0, 1e-3);
}

TEST_CASE("disturbances oppose motion and start on time") {
    AxisPlantParams m;
    m.coulomb_v = 0.1;
    m.load_step_v = 0.5;
    m.load_step_time_s = 0.01;
    AxisPlantState s;
    s.v = 3.0;
    CHECK_NEAR(disturbance_v(m, s, 0.0), 0.1, 1e-15);
    CHECK_NEAR(disturbance_v(m, s, 0.02), 0.6, 1e-15);
    s.v = -3.0;
    CHECK_NEAR(disturbance_v(m, s, 0.0), -0.1, 1e-15);
    m.kv = -1;
    CHECK_THROWS(validate(m));
}
