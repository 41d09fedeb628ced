#pragma once
/// @file rhc_controller.hpp
/// The receding-horizon LQ contouring controller (paper section 3, corrected in DESIGN.md
/// section 5), for any number of axes q = 1..6, with optional integral action.
///
/// Model, per axis the first-order design model discretised exactly, axes stacked as
/// x = [p_1 v_1 ... p_q v_q]^T, with the P position loops closed:
///   x(i+1) = Abar x(i) + B u(i) + w(i),  Abar = A - B Kp_sel,  w(i) = B Kp R(i)
///   eps(i) = C(i) x(i) + d(i),           C(i) = -M(i) S_p,   d(i) = M(i) Rc(i),  M = I - t t^T
/// Cost over the horizon N from step k:
///   J = eps(k+N)^T S eps(k+N) + sum_{i=k}^{k+N-1} [eps(i)^T Q eps(i) + u(i)^T R u(i)]
/// Only u(k) is applied. With integral action the state is augmented by z, the integrated
/// contour error (mm s): z(i+1) = z(i) + Ts eps(i), and z(i)^T W z(i) joins every stage.

#include <string>
#include <vector>

#include <Eigen/Cholesky>

#include "contourlab/contour_estimator.hpp"
#include "contourlab/controller.hpp"

namespace contourlab {

/// Largest state of the controller's model: 2 per axis plus q integrator states.
inline constexpr int kMaxRhcStates = 3 * kMaxAxes;

/// Matrices and vectors of the controller's model. Their storage is fixed at the largest
/// size, so nothing in compute() (temporaries included) touches the heap.
using RhcMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxRhcStates, kMaxRhcStates>;
using RhcInputMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxRhcStates, kMaxAxes>;
using RhcOutputMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxAxes, kMaxRhcStates>;
using RhcVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxRhcStates, 1>;
using AxisMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxAxes, kMaxAxes>;

/// Tuning of the receding-horizon controller. The defaults are the project's (see
/// python/contourlab/controllers.py): stable on every shipped machine preset with a factor
/// 2.5 of margin in Q/R on the worst one, the 50 % mismatched table.
struct RhcSettings {
    int horizon = 20;       ///< N, control steps (>= 1)
    double q = 1000.0;      ///< stage contour-error weight Q, 1/mm^2 (>= 0)
    double s = 1000.0;      ///< terminal contour-error weight S, 1/mm^2 (>= 0)
    double r = 1.0;         ///< control-effort weight R, 1/V^2 (> 0), every axis
    AxisVector r_axis;      ///< per-axis R, 1/V^2 (empty: r on every axis)
    ContourEstimator estimator = ContourEstimator::foot;
    double integral = 0;    ///< weight W of the integrated contour error, 1/(mm^2 s^2); 0: no integral action

    /// Throws Error naming the bad field.
    void validate() const;
};

/// The receding-horizon LQ contouring controller. reset() sizes everything; compute()
/// solves the horizon's backward Riccati recursion and returns u(k), without allocating.
class RhcController final : public Controller {
public:
    /// @throws Error on invalid settings
    explicit RhcController(RhcSettings settings);

    std::string name() const override { return "rhc"; }
    int horizon() const override { return settings_.horizon; }
    bool needs_foot() const override { return settings_.estimator == ContourEstimator::foot; }
    /// @throws Error when a per-axis R does not match the machine's axes
    void reset(const MachineModel& machine) override;
    /// Without a path or a foot point in the context, the `foot` estimator falls back to
    /// `reference`.
    void compute(const ControlContext& context, AxisVector& u) override;

    const RhcSettings& settings() const { return settings_; }
    /// Number of axes q and model states (2q, or 3q with integral action) after reset().
    int axes() const { return q_; }
    int states() const { return n_; }
    /// Closed-P-loop model after reset(): Abar (2q x 2q), B (2q x q), Kp (q, V/mm).
    const RhcMatrix& closed_loop_a() const { return a_bar_; }
    const RhcInputMatrix& input_b() const { return b_; }
    const AxisVector& kp() const { return kp_; }
    /// Integrated contour error z the next compute() starts from, mm s (q entries; zero
    /// without integral action).
    const AxisVector& integrator() const { return z_; }
    /// The contour-error estimate of the last compute() at its step k, mm.
    const AxisVector& last_estimate() const { return eps_now_; }

private:
    // Rc(i) and t(i) for every stage, from the estimator.
    void stage_points(const ControlContext& ctx);
    // Stage i's contour-error map eps(i) = C x + d into c_i_, d_i_.
    void stage_output(int i);
    // The dynamics of the stage whose output stage_output() just built, into a_i_ and w_i_:
    // the closed P loops driven by R(i), and with integral action z+ = z + Ts (C x + d).
    void stage_dynamics(const double* reference_row);

    RhcSettings settings_;
    int q_ = 0, n_ = 0, nx_ = 0;  // axes, model states, plant states (2q)
    double ts_ = 1e-3;
    AxisCoordinates coords_;
    AxisVector kp_, r_diag_, z_, eps_now_;
    RhcMatrix a_bar_;      // 2q x 2q
    RhcInputMatrix b_;     // n x q (zero rows for z)
    // Per stage i = 0..N: linearisation point Rc(i) and unit tangent t(i) in axis space.
    std::vector<AxisVector> rc_, t_;
    FootCarrier carrier_;
    // Recursion workspace.
    RhcMatrix a_i_, h_, h_next_, ph_;
    RhcVector hv_, hv_next_, w_i_, x0_, g_;
    RhcInputMatrix hb_;
    RhcOutputMatrix c_i_, kgain_;
    RhcMatrix cqc_;
    RhcVector cqd_;
    AxisMatrix m_i_, gram_;
    AxisVector d_i_, tmp_q_;
    Eigen::LLT<AxisMatrix> llt_;
};

}  // namespace contourlab
