#pragma once
/// @file rhc_model.hpp
/// Internal: what the RHC's kernels are given, the model and one step's stage data, and
/// the interface they share (docs/design.md section 5.1).
///
/// One state-order convention inside the kernels: states are ordered by kind,
///   x = [p_1 .. p_q, v_1 .. v_q (, z_1 .. z_q)],
/// so that every matrix of the model is a grid of q x q blocks, and most blocks are
/// diagonal. (RhcController's public matrices, closed_loop_a() and input_b(), keep the
/// paper's per-axis order [p_1 v_1 .. p_q v_q]; RhcController::reset() is the one place
/// that maps one to the other.) With the P loops closed:
///   Abar = [a11 a12; a21 a22], B = [bp; bv], every block diagonal (q entries each);
///   with integral action A gains the row [-Ts M(i)  0  I] and B a zero block.

#include "contourlab/rhc_cost.hpp"
#include "contourlab/types.hpp"

namespace contourlab::detail {

/// Model constants of one controller: per-axis diagonals of the closed-P-loop design model,
/// the effort weights and the cost.
struct RhcModel {
    int axes = 0;     ///< q
    int horizon = 0;  ///< N, control steps
    double ts = 0;    ///< control period, s
    RhcCost cost;
    AxisVector a11, a12, a21, a22, bp, bv;  ///< blocks of Abar and B (q entries)
    AxisVector r;                           ///< effort weight per axis, 1/V^2
};

/// One step's stage data: contiguous row-major arrays of q columns, stage 0 being step k.
struct RhcStages {
    const double* tangent = nullptr;  ///< (N+1) rows: unit (or zero) t(i)
    const double* target = nullptr;   ///< (N+1) rows: weighted targets tau(i) (rhc_cost.hpp), mm/mm^2
    const double* base = nullptr;     ///< N rows: base command Kp R(i) + feedforward(i), V; w(i) = B base(i)
    const double* offset = nullptr;   ///< (N+1) rows: d(i) = M Rc(i), mm, the integrators' input
};

/// A kernel solves the horizon problem of one group of axes.
class RhcKernelBase {
public:
    virtual ~RhcKernelBase() = default;
    /// u(k) (V) for the state: positions p (mm), velocities v (mm/s) and, with integral
    /// action, integrators z (mm s).
    virtual void solve(const RhcStages& stages, const AxisVector& p, const AxisVector& v, const AxisVector& z,
                       AxisVector& u) = 0;
    /// G_0 = R + B^T H_1 B of the last solve(): the Hessian of the cost in u(k), q x q.
    virtual void first_stage_hessian(AxisMatrix& g) const = 0;
};

}  // namespace contourlab::detail
