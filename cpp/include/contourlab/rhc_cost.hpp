#pragma once
/// @file rhc_cost.hpp
/// The receding-horizon controller's cost, the one description every kernel reads
/// (docs/design.md section 5.2).
///
/// At stage i the tool position P(i) is compared with the path in the path's own frame at
/// the linearisation point Rc(i), unit tangent t(i), M = I - t t^T, T = t t^T:
///   contour (normal) error  eps(i) = M (Rc(i) - P(i))
///   lag (tangential) error  l(i)   = T (Rc(i) + lag(i) t - P(i))
/// where lag(i) is the arc length from Rc(i) forward to the reference R(i) (0 for the
/// `reference` estimator, Rc = R). The lag term is the linearised progress error of model
/// predictive contouring control: it makes standing still (or falling back along the path)
/// cost something, which the contour error alone never does.
///   J = sum_{i<N} [eps^T Q eps + l^T L l + z^T W z + u^T R u] + eps_N^T S eps_N + l_N^T L_N l_N + z_N^T W z_N
/// with z the integrated contour error (integral action, W > 0 only).
///
/// In the stacked state the position block of each stage's Hessian is
///   C^T W_i C = Q M + L T = a I + b t t^T,   a = Q, b = L - Q,
/// and its linear term is -tau(i) on the positions, with the weighted target
///   tau(i) = Q M Rc + L T (Rc + lag t) = a Rc + b t (t . Rc) + L lag t.
/// Changing the cost means changing this file: the kernels only ever ask it for (a, b) and
/// tau.

#include <cmath>

#include "contourlab/types.hpp"

namespace contourlab {

/// The weights of the RHC's cost. Units: Q, S, L, L_N in 1/mm^2, W in 1/(mm^2 s^2); the
/// control-effort weight R (1/V^2) is per axis and lives in RhcSettings.
struct RhcCost {
    double contour = 0;           ///< Q, stages 0..N-1
    double terminal_contour = 0;  ///< S, stage N
    double lag = 0;               ///< L, stages 0..N-1
    double terminal_lag = 0;      ///< L_N, stage N
    double integral = 0;          ///< W, every stage (0: no integral action)

    /// The position-block weight a I + b t t^T of one stage.
    struct PositionWeight {
        double identity = 0;  ///< a, 1/mm^2
        double tangent = 0;   ///< b, 1/mm^2
        double lag = 0;       ///< L (or L_N), 1/mm^2, for the lag part of the target
    };

    /// The weight of a running stage (terminal = false) or of stage N.
    PositionWeight stage(bool terminal) const {
        const double normal = terminal ? terminal_contour : contour;
        const double tangential = terminal ? terminal_lag : lag;
        return {normal, tangential - normal, tangential};
    }
};

/// tau = a Rc + b t (t . Rc) + L lag t, the stage's weighted target (q entries, mm/mm^2),
/// for a unit (or zero) tangent t, linearisation point rc (mm) and lag (mm).
/// A zero tangent (the machine stands) leaves tau = a Rc: all of the error is contour error.
template <class Tangent, class Point, class Out>
inline void weighted_target(const RhcCost::PositionWeight& w, const Tangent& t, const Point& rc, double lag_mm,
                            Out& tau) {
    double along = 0;
    for (Eigen::Index j = 0; j < t.size(); ++j) along += t[j] * rc[j];
    const double scale = w.tangent * along + w.lag * lag_mm;
    for (Eigen::Index j = 0; j < t.size(); ++j) tau[j] = w.identity * rc[j] + scale * t[j];
}

}  // namespace contourlab
