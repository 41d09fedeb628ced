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

#include <memory>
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

namespace detail {
class RhcKernelBase;
struct RhcStages;
}

/// The receding-horizon LQ contouring controller. reset() sizes everything; compute()
/// solves the horizon's backward Riccati recursion and returns u(k), without allocating.
///
/// The recursion exploits the model's structure (block-diagonal A and B, the projector in
/// C^T Q C, symmetric H) and runs on fixed-size matrices for q = 1 to 3. When the stage
/// tangents repeat bit for bit from one step to the next (a straight move), the matrix half
/// of the recursion is reused, and u becomes a fixed linear map of the state and the window.
/// On machines of up to three axes, axes that stand over the whole window (zero tangent
/// component at every stage) are solved apart from the moving ones: the problem is block
/// diagonal between them, so a planar contour on a three-axis mill costs a two-axis step.
/// Implementation: cpp/src/rhc_kernel.hpp.
class RhcController final : public Controller {
public:
    /// @throws Error on invalid settings
    explicit RhcController(RhcSettings settings);
    ~RhcController() override;
    RhcController(const RhcController&) = delete;
    RhcController& operator=(const RhcController&) = delete;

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
    /// Closed-P-loop model after reset(), states [p_1 v_1 ... p_q v_q]: Abar (2q x 2q),
    /// B (2q x q, and zero rows for the integrators), Kp (q, V/mm).
    const RhcMatrix& closed_loop_a() const { return a_bar_; }
    const RhcInputMatrix& input_b() const { return b_; }
    const AxisVector& kp() const { return kp_; }
    /// Integrated contour error z the next compute() starts from, mm s (q entries; zero
    /// without integral action).
    const AxisVector& integrator() const { return z_; }
    /// The contour-error estimate of the last compute() at its step k, mm.
    const AxisVector& last_estimate() const { return eps_now_; }

private:
    // Rc(i) and unit t(i) for every stage, from the estimator; returns the Rc array.
    const double* stage_points(const ControlContext& ctx);
    // Solve the axes in mask (bit a: axis a) as a problem of their own, into their entries of u.
    void solve_group(unsigned mask, const detail::RhcStages& stages, const ControlContext& ctx, AxisVector& u);

    // Machines with up to this many axes get a kernel for every group of axes.
    static constexpr int kMaxSplitAxes = 3;

    RhcSettings settings_;
    int q_ = 0, n_ = 0, nx_ = 0;  // axes, model states, plant states (2q)
    double ts_ = 1e-3;
    AxisCoordinates coords_;
    AxisVector kp_, z_, eps_now_, point_, tangent_;
    RhcMatrix a_bar_;      // 2q x 2q
    RhcInputMatrix b_;     // n x q (zero rows for z)
    // Per stage i = 0..N, row-major (N+1) x q: linearisation points Rc(i) and unit tangents.
    std::vector<double> rc_, t_;
    FootCarrier carrier_;
    // kernels_[mask] solves the axes in mask; full_mask_ is the whole machine.
    std::vector<std::unique_ptr<detail::RhcKernelBase>> kernels_;
    unsigned full_mask_ = 0;
    // A group's stage arrays and state, gathered.
    std::vector<double> sub_reference_, sub_tangent_, sub_point_;
    AxisVector sub_p_, sub_v_, sub_z_, sub_u_;
};

}  // namespace contourlab
