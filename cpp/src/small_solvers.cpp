#include "small_solvers.hpp"

namespace contourlab::detail {

bool box_constrained_minimum(const AxisMatrix& g, const AxisVector& unconstrained, const AxisVector& lo,
                             const AxisVector& hi, AxisVector& u) {
    const int n = static_cast<int>(unconstrained.size());
    // -1: at its lower bound, +1: at its upper bound, 0: free.
    int bound[kMaxAxes];
    bool any = false;
    for (int j = 0; j < n; ++j) {
        bound[j] = unconstrained[j] < lo[j] ? -1 : unconstrained[j] > hi[j] ? 1 : 0;
        any = any || bound[j] != 0;
    }
    u = unconstrained;
    if (!any) return false;
    // Each pass either fixes a violated unknown or frees a wrongly fixed one; a strictly
    // convex box problem has few active-set changes, and the bound guards against cycling
    // on rounding.
    for (int pass = 0; pass < 4 * n + 4; ++pass) {
        int free_index[kMaxAxes];
        int m = 0;
        for (int j = 0; j < n; ++j) {
            if (bound[j] < 0) u[j] = lo[j];
            if (bound[j] > 0) u[j] = hi[j];
            if (bound[j] == 0) free_index[m++] = j;
        }
        // G_FF (u_F - u*_F) = -G_FA (u_A - u*_A).
        if (m > 0) {
            AxisMatrix gff(m, m), l(m, m);
            AxisVector rhs(m), inv_d(m);
            for (int a = 0; a < m; ++a) {
                double s = 0;
                for (int j = 0; j < n; ++j)
                    if (bound[j] != 0) s -= g(free_index[a], j) * (u[j] - unconstrained[j]);
                rhs[a] = s;
                for (int b = 0; b < m; ++b) gff(a, b) = g(free_index[a], free_index[b]);
            }
            ldlt_factor(gff, l, inv_d, m);
            solve_unit_lower(l, rhs, m);
            for (int a = 0; a < m; ++a) rhs[a] *= inv_d[a];
            solve_unit_lower_transposed(l, rhs, m);
            for (int a = 0; a < m; ++a) u[free_index[a]] = unconstrained[free_index[a]] + rhs[a];
        }
        // A free unknown outside its box: fix the worst one at its bound and solve again.
        int worst = -1;
        double worst_by = 0;
        for (int a = 0; a < m; ++a) {
            const int j = free_index[a];
            const double by = std::max(lo[j] - u[j], u[j] - hi[j]);
            if (by > worst_by) {
                worst_by = by;
                worst = j;
            }
        }
        if (worst >= 0) {
            bound[worst] = u[worst] < lo[worst] ? -1 : 1;
            continue;
        }
        // A fixed unknown the cost would rather move inside: its gradient component
        // 2 (G (u - u*))_j points out of the box at the bound it sits on. Free the worst.
        worst = -1;
        worst_by = 0;
        for (int j = 0; j < n; ++j) {
            if (bound[j] == 0) continue;
            double grad = 0;
            for (int k = 0; k < n; ++k) grad += g(j, k) * (u[k] - unconstrained[k]);
            const double wrong = bound[j] < 0 ? -grad : grad;  // > 0: inward is downhill
            if (wrong > worst_by) {
                worst_by = wrong;
                worst = j;
            }
        }
        if (worst < 0) break;
        bound[worst] = 0;
    }
    for (int j = 0; j < n; ++j) u[j] = std::clamp(u[j], lo[j], hi[j]);
    return true;
}

}  // namespace contourlab::detail
