#pragma once
/// @file plant.hpp
/// The simulated "truth" of one servo axis: its closed velocity loop (paper eq. 22 or the
/// first-order loop), with the optional non-ideal effects of docs/design.md section 3.5.

#include <cstdint>

namespace contourlab {

/// Order of the velocity-loop model used as the plant.
enum class PlantOrder : std::uint8_t {
    first = 1,   ///< tau v' + v = kv Vc
    second = 2,  ///< v'' + 2 zeta wn v' + wn^2 v = kv wn^2 Vc
};

/// Parameters of one axis's plant. Disturbances are expressed as an equivalent velocity
/// command in volts that subtracts from Vc at the input of the velocity loop.
struct AxisPlantParams {
    PlantOrder order = PlantOrder::second;
    double kv = 75.0;        ///< steady-state velocity gain, (mm/s)/V
    double wn = 6389.5;      ///< natural frequency (second order), rad/s
    double zeta = 0.5731;    ///< damping ratio (second order)
    double tau = 0.0003;     ///< time constant (first order), s
    double coulomb_v = 0;    ///< Coulomb friction, V, opposing the direction of motion
    double viscous_v_per_mm_s = 0;  ///< viscous friction, V per mm/s
    double load_step_v = 0;  ///< step load from load_step_time_s on, V
    double load_step_time_s = 0;   ///< when the step load starts, s
    double load_sine_v = 0;  ///< amplitude of a sinusoidal load, V
    double load_sine_hz = 0; ///< frequency of the sinusoidal load, Hz
};

/// State of one axis: position (mm), velocity (mm/s), acceleration (mm/s^2; unused by the
/// first-order plant).
struct AxisPlantState {
    double p = 0, v = 0, a = 0;
};

/// Equivalent disturbance (V) acting on the axis at time t (s) in state s.
double disturbance_v(const AxisPlantParams& params, const AxisPlantState& s, double t);

/// Advance one axis by one classical RK4 step of length h (s) under the held command vc (V),
/// starting at time t (s). The disturbance is evaluated at the start of the step and held
/// over it (friction's sign change would make the ODE stiff otherwise).
void rk4_step(const AxisPlantParams& params, AxisPlantState& state, double vc, double t, double h);

/// Whole control periods of a disturbance-free axis. Without disturbances the plant is
/// linear and time-invariant and the command is held, so `substeps` RK4 steps of length h
/// compose into one affine map of the state, x+ = Phi x + gamma vc: the same integration
/// (the same polynomial in h of the same matrix), evaluated as 12 multiply-adds instead of
/// substeps x 4 derivative evaluations. It agrees with the step-by-step loop to rounding.
struct PlantPeriodMap {
    double phi[3][3] = {};  ///< state rows p, v, a by columns p, v, a
    double gamma[3] = {};   ///< response to vc = 1 V
};

/// The period map of an axis, or false when it has Coulomb friction or a load, whose
/// dependence on the state's sign and on time rk4_step has to follow sub-step by sub-step
/// (viscous friction, linear in the velocity, is in the map).
bool period_map(const AxisPlantParams& params, double h, int substeps, PlantPeriodMap& map);

/// Advance one axis by one control period with the held command vc (V).
inline void advance(const PlantPeriodMap& m, AxisPlantState& s, double vc) {
    const double p = s.p, v = s.v, a = s.a;
    s.p = m.phi[0][0] * p + m.phi[0][1] * v + m.phi[0][2] * a + m.gamma[0] * vc;
    s.v = m.phi[1][0] * p + m.phi[1][1] * v + m.phi[1][2] * a + m.gamma[1] * vc;
    s.a = m.phi[2][0] * p + m.phi[2][1] * v + m.phi[2][2] * a + m.gamma[2] * vc;
}

/// Check a parameter set; throws Error naming the bad field.
void validate(const AxisPlantParams& params);

}  // namespace contourlab
