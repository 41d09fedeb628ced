#pragma once
/// @file small_solvers.hpp
/// Internal: the dense solves of at most kMaxAxes unknowns the RHC needs, written once.
///
/// G = L D L^T with L unit lower triangular and D diagonal (no square roots): G = R + B^T H B
/// is symmetric positive definite (R > 0, H >= 0). Only the strictly lower part of L is
/// ever read, so a factor may keep anything on and above its diagonal. The box-constrained
/// step solves min (u - u*)^T G (u - u*) over lo <= u <= hi, the first input of the horizon
/// problem under the drives' command limits (docs/design.md section 5.4).

#include <algorithm>
#include <cmath>

#include "contourlab/types.hpp"

namespace contourlab::detail {

/// x <- L^-1 x, L unit lower triangular (n x n).
template <class Factor, class Vector>
inline void solve_unit_lower(const Factor& l, Vector& x, int n) {
    for (int j = 1; j < n; ++j)
        for (int k = 0; k < j; ++k) x[j] -= l(j, k) * x[k];
}

/// x <- L^-T x, L unit lower triangular.
template <class Factor, class Vector>
inline void solve_unit_lower_transposed(const Factor& l, Vector& x, int n) {
    for (int j = n - 2; j >= 0; --j)
        for (int k = j + 1; k < n; ++k) x[j] -= l(k, j) * x[k];
}

/// m <- m L^-T: m's columns, m_j -= sum_{k<j} l_jk m_k, L unit lower triangular.
template <class Factor, class Matrix>
inline void right_solve_unit_lower_transposed(const Factor& l, Matrix& m, int n) {
    for (int j = 1; j < n; ++j)
        for (int k = 0; k < j; ++k) m.col(j) -= l(j, k) * m.col(k);
}

/// m <- m L^-1: m's columns from the last, m_j -= sum_{k>j} l_kj m_k, L unit lower triangular.
template <class Factor, class Matrix>
inline void right_solve_unit_lower(const Factor& l, Matrix& m, int n) {
    for (int j = n - 2; j >= 0; --j)
        for (int k = j + 1; k < n; ++k) m.col(j) -= l(k, j) * m.col(k);
}

/// G = L D L^T of a symmetric positive definite n x n matrix (its lower triangle is read):
/// l's strictly lower part and inv_d = 1 / D. A vanishing pivot leaves inf or NaN, which the
/// simulation reports as a non-finite command.
template <class Matrix, class Factor, class Vector>
inline void ldlt_factor(const Matrix& g, Factor& l, Vector& inv_d, int n) {
    double d[kMaxAxes];
    for (int j = 0; j < n; ++j) {
        double dj = g(j, j);
        for (int k = 0; k < j; ++k) dj -= l(j, k) * l(j, k) * d[k];
        d[j] = dj;
        inv_d[j] = 1.0 / dj;
        for (int r = j + 1; r < n; ++r) {
            double s = g(r, j);
            for (int k = 0; k < j; ++k) s -= l(r, k) * l(j, k) * d[k];
            l(r, j) = s * inv_d[j];
        }
    }
}

/// The same factors for n = 1, 2, 3 from the leading principal minors D_j of G
/// (d_j = D_j / D_{j-1}): the divisions are independent of each other, so they run side by
/// side instead of one after the other on a recursion's latency chain.
template <int N, class Matrix, class Factor, class Vector>
inline void ldlt_factor_by_minors(const Matrix& g, Factor& l, Vector& inv_d) {
    static_assert(N >= 1 && N <= 3, "by minors for 1 to 3 unknowns");
    l.setZero();
    if constexpr (N == 1) {
        inv_d[0] = 1.0 / g(0, 0);
    } else if constexpr (N == 2) {
        const double det = g(0, 0) * g(1, 1) - g(1, 0) * g(1, 0);
        const double i0 = 1.0 / g(0, 0), idet = 1.0 / det;
        l(1, 0) = g(1, 0) * i0;
        inv_d[0] = i0;
        inv_d[1] = g(0, 0) * idet;
    } else {
        const double m01 = g(0, 0) * g(1, 1) - g(1, 0) * g(1, 0);
        const double c0 = g(1, 1) * g(2, 2) - g(2, 1) * g(2, 1);
        const double c1 = g(1, 0) * g(2, 2) - g(2, 1) * g(2, 0);
        const double c2 = g(1, 0) * g(2, 1) - g(1, 1) * g(2, 0);
        const double det = g(0, 0) * c0 - g(1, 0) * c1 + g(2, 0) * c2;
        const double i0 = 1.0 / g(0, 0), i1 = 1.0 / m01, i2 = 1.0 / det;
        l(1, 0) = g(1, 0) * i0;
        l(2, 0) = g(2, 0) * i0;
        l(2, 1) = (g(0, 0) * g(2, 1) - g(2, 0) * g(1, 0)) * i1;
        inv_d[0] = i0;
        inv_d[1] = g(0, 0) * i1;
        inv_d[2] = m01 * i2;
    }
}

/// G from its factors: G = L D L^T (n x n, both triangles written).
template <class Factor, class Vector, class Matrix>
inline void ldlt_product(const Factor& l, const Vector& inv_d, Matrix& g, int n) {
    for (int r = 0; r < n; ++r)
        for (int c = 0; c <= r; ++c) {
            double s = 0;
            for (int k = 0; k <= c; ++k) {
                const double lr = k == r ? 1.0 : l(r, k), lc = k == c ? 1.0 : l(c, k);
                s += lr * lc / inv_d[k];
            }
            g(r, c) = s;
            g(c, r) = s;
        }
}

/// u = argmin (u - u*)^T G (u - u*) subject to lo <= u <= hi (n <= kMaxAxes unknowns, G
/// symmetric positive definite), by a primal active set: clamp, then re-solve the free
/// unknowns given the clamped ones, releasing a clamped one whose multiplier says the
/// optimum lies inside its bound. A strictly convex problem over a box; the loop ends in at
/// most a few passes (bounded, in case of rounding). Returns false when no bound was active
/// (u = u*, untouched).
bool box_constrained_minimum(const AxisMatrix& g, const AxisVector& unconstrained, const AxisVector& lo,
                             const AxisVector& hi, AxisVector& u);

}  // namespace contourlab::detail
