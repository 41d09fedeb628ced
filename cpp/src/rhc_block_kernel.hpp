#pragma once
/// @file rhc_block_kernel.hpp
/// Internal: the RHC's common case, 1 to 3 axes without integral action, written on the
/// q x q blocks of H = [Hpp Hpv; Hvp Hvv] (Hpp, Hvv symmetric, Hvp = Hpv^T) as arrays
/// (docs/design.md section 5.3). With every block of A and B diagonal, each block of
/// A^T P A and of B^T H B is a sum of four element-wise products of the blocks with constant
/// outer products of the model's diagonals (made once, at construction): no matrix product
/// is left in the matrix recursion but the rank-q downdate. The sums are exactly symmetric
/// without mirroring: the coefficient of the (i, j) entry of Hpp is a_i a_j, the Hpv and Hvp
/// terms are summed as a pair, and each downdate term is d_k (y y^T). The pivots of
/// G = L D L^T come from its leading principal minors (small_solvers.hpp). The vector
/// recursion for h runs in the same loop, in the matrix recursion's shadow.
///
/// Each stage's position weight a I + b t t^T and weighted target tau come from the cost
/// description (rhc_cost.hpp); the base commands Kp R(i) + feedforward(i) from the stages.
///
/// When the next step's tangents are bit for bit those of the kept factors (a straight
/// move), u is a fixed linear map of the state and the stage data (build_gains()).

#include <array>
#include <cstring>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "rhc_model.hpp"
#include "small_solvers.hpp"

namespace contourlab::detail {

template <int Axes>
class RhcBlockKernel final : public RhcKernelBase {
    static_assert(Axes >= 1 && Axes <= 3, "RhcBlockKernel is written for 1 to 3 axes");
    using Blk = Eigen::Array<double, Axes, Axes>;
    using Vec = Eigen::Array<double, Axes, 1>;
    using Coeffs = std::array<Blk, 4>;

    // Stage factors kept for the next step: the strictly lower part of L and 1/D of
    // G_i = L D L^T, and the position and velocity row blocks of H_{i+1} B and of
    // Y_i = H_{i+1} B L^-T. Built in registers and stored whole: a vector read of scalar
    // writes would stall on store forwarding.
    struct Stage {
        Blk sl, hb_p, hb_v, y_p, y_v;
        Vec inv_d;
    };

public:
    explicit RhcBlockKernel(const RhcModel& model) : m_(model) {
        for (auto [dst, src] : {std::pair{&a11_, &model.a11}, {&a12_, &model.a12}, {&a21_, &model.a21},
                                {&a22_, &model.a22}, {&bp_, &model.bp}, {&bv_, &model.bv}, {&r_, &model.r}})
            *dst = load(src->data());
        auto outer = [](const Vec& a, const Vec& b) { return Blk(a.matrix() * b.matrix().transpose()); };
        const Vec ones = Vec::Ones();
        eye_ = Blk(Eigen::Matrix<double, Axes, Axes>::Identity());
        // Block (r, c) of a congruence X^T H Y with diagonal blocks: the sum over s, t of
        // (x_sr x_tc^T) o H_st; each coefficient array is one such outer product.
        g_ = {outer(bp_, bp_), outer(bp_, bv_), outer(bv_, bp_), outer(bv_, bv_)};
        tpp_ = {outer(a11_, a11_), outer(a11_, a21_), outer(a21_, a11_), outer(a21_, a21_)};
        tpv_ = {outer(a11_, a12_), outer(a11_, a22_), outer(a21_, a12_), outer(a21_, a22_)};
        tvp_ = {outer(a12_, a11_), outer(a12_, a21_), outer(a22_, a11_), outer(a22_, a21_)};
        tvv_ = {outer(a12_, a12_), outer(a12_, a22_), outer(a22_, a12_), outer(a22_, a22_)};
        bp_cols_ = outer(ones, bp_);
        bv_cols_ = outer(ones, bv_);
        r_diag_ = Blk(Eigen::Matrix<double, Axes, Axes>(r_.matrix().asDiagonal()));
        stages_.resize(static_cast<std::size_t>(model.horizon));  // written before first read
        gain_r_.resize(static_cast<std::size_t>(model.horizon + 1));
        gain_d_.resize(static_cast<std::size_t>(model.horizon + 1));
        t_cache_.assign(static_cast<std::size_t>(model.horizon + 1) * Axes, 0.0);
    }

    void solve(const RhcStages& st, const AxisVector& position, const AxisVector& velocity, const AxisVector&,
               AxisVector& u) override {
        const int N = m_.horizon;
        constexpr std::size_t stage_bytes = Axes * sizeof(double);
        Vec hp, hv, gp = Vec::Zero(), gv = Vec::Zero();  // gp, gv: set by both branches below
        // Terminal h_N = -tau_N on the positions.
        hp = -load(st.target + N * Axes);
        hv.setZero();
        if (!cache_valid_ ||
            std::memcmp(t_cache_.data() + Axes, st.tangent + Axes, static_cast<std::size_t>(N) * stage_bytes) != 0) {
            recursion(st, hp, hv, gp, gv);
            std::memcpy(t_cache_.data(), st.tangent, static_cast<std::size_t>(N + 1) * stage_bytes);
            cache_valid_ = true;
            gains_valid_ = false;
        } else {
            // H_1..H_N depend on t(1..N) alone: the same tangents, the same factors, and the
            // same linear map from the state and the stage data to u.
            if (!gains_valid_) build_gains();
            apply_gains(st, position, velocity, u);
            return;
        }
        // u(k) = -G_0^-1 B^T (H_1 (A_0 x + w_0) + h_1); gp, gv hold H_1 w_0 + h_1.
        const Vec p = load(position.data()), v = load(velocity.data());
        const Vec xp = a11_ * p + a12_ * v, xv = a21_ * p + a22_ * v;
        gp += (h1_pp_.matrix() * xp.matrix() + h1_pv_.matrix() * xv.matrix()).array();
        gv += (h1_vp_.matrix() * xp.matrix() + h1_vv_.matrix() * xv.matrix()).array();
        const Stage& s0 = stages_[0];
        Vec c = bp_ * gp + bv_ * gv;
        solve_unit_lower(s0.sl, c, Axes);
        c *= s0.inv_d;
        solve_unit_lower_transposed(s0.sl, c, Axes);
        for (int a = 0; a < Axes; ++a) u[a] = -c[a];
    }

    void first_stage_hessian(AxisMatrix& g) const override {
        g.resize(Axes, Axes);
        ldlt_product(stages_[0].sl, stages_[0].inv_d, g, Axes);
    }

private:
    using Mat = Eigen::Matrix<double, Axes, Axes>;

    // With the factors fixed, u is linear in the state and the stage data:
    //   u = Kx_p p + Kx_v v + sum_{i<N} Kr_i base(i) + sum_{i>=1} Kd_i tau_i.
    // Unrolling the h recursion, h_i = F_i (h_{i+1} + H_{i+1} B base(i)) - S_p^T tau_i with
    // F_i = A^T (I - Y_i D_i^-1 L_i^-1 B^T), and u = K (H_1 (A_0 x + w_0) + h_1) with
    // K = -G_0^-1 B^T, gives the gains through Gamma_1 = K, Gamma_{i+1} = Gamma_i F_i:
    //   Kr_0 = K H_1 B, Kr_i = Gamma_{i+1} H_{i+1} B, Kd_i = -Gamma_i S_p^T (i = 1..N).
    // Applying them is a sum of independent small products instead of the recursion's chain.
    void build_gains() {
        const int N = m_.horizon;
        const Stage& s0 = stages_[0];
        // G_0^-1 = L^-T D^-1 L^-1, column by column.
        Mat ginv;
        for (int j = 0; j < Axes; ++j) {
            Vec e = Vec::Zero();
            e[j] = 1.0;
            solve_unit_lower(s0.sl, e, Axes);
            e *= s0.inv_d;
            solve_unit_lower_transposed(s0.sl, e, Axes);
            ginv.col(j) = e.matrix();
        }
        // K = -G_0^-1 B^T in blocks: gamma_p = -G^-1 diag(bp), gamma_v = -G^-1 diag(bv).
        Mat gp = -ginv * bp_.matrix().asDiagonal(), gv = -ginv * bv_.matrix().asDiagonal();
        // Kx = K H_1 A_0.
        const Mat khp = gp * h1_pp_.matrix() + gv * h1_vp_.matrix();
        const Mat khv = gp * h1_pv_.matrix() + gv * h1_vv_.matrix();
        gain_xp_ = khp * a11_.matrix().asDiagonal();
        gain_xp_.noalias() += khv * a21_.matrix().asDiagonal();
        gain_xv_ = khp * a12_.matrix().asDiagonal();
        gain_xv_.noalias() += khv * a22_.matrix().asDiagonal();
        gain_r_[0] = gp * s0.hb_p.matrix() + gv * s0.hb_v.matrix();
        for (int i = 1; i < N; ++i) {
            const Stage& s = stages_[static_cast<std::size_t>(i)];
            gain_d_[static_cast<std::size_t>(i)] = -gp;
            // X = Gamma A^T, then Gamma F_i = X - (X Y) D^-1 L^-1 B^T.
            const Mat xp = gp * a11_.matrix().asDiagonal() + gv * a12_.matrix().asDiagonal();
            const Mat xv = gp * a21_.matrix().asDiagonal() + gv * a22_.matrix().asDiagonal();
            Mat w = (xp * s.y_p.matrix() + xv * s.y_v.matrix()) * s.inv_d.matrix().asDiagonal();
            right_solve_unit_lower(s.sl, w, Axes);
            gp = xp - w * bp_.matrix().asDiagonal();
            gv = xv - w * bv_.matrix().asDiagonal();
            gain_r_[static_cast<std::size_t>(i)] = gp * s.hb_p.matrix() + gv * s.hb_v.matrix();
        }
        gain_d_[static_cast<std::size_t>(N)] = -gp;
        gains_valid_ = true;
    }

    void apply_gains(const RhcStages& st, const AxisVector& position, const AxisVector& velocity,
                     AxisVector& u) const {
        const int N = m_.horizon;
        const Vec p = load(position.data()), v = load(velocity.data());
        Eigen::Matrix<double, Axes, 1> acc = gain_xp_ * p.matrix() + gain_xv_ * v.matrix();
        Eigen::Matrix<double, Axes, 1> acc2 = Eigen::Matrix<double, Axes, 1>::Zero();
        for (int i = 0; i < N; ++i) {
            acc.noalias() += gain_r_[static_cast<std::size_t>(i)] * load(st.base + i * Axes).matrix();
            acc2.noalias() += gain_d_[static_cast<std::size_t>(i + 1)] * load(st.target + (i + 1) * Axes).matrix();
        }
        for (int a = 0; a < Axes; ++a) u[a] = acc[a] + acc2[a];
    }

    // Everything called from the recursion's loop is inlined: a call would push the
    // loop-carried blocks through memory.
    // Y = H B L^-T from the stage's H B and L, and the stage's factors kept for the next step.
    EIGEN_ALWAYS_INLINE void keep_stage(Stage& f, int i) {
        f.y_p = f.hb_p;
        f.y_v = f.hb_v;
        right_solve_unit_lower_transposed(f.sl, f.y_p, Axes);
        right_solve_unit_lower_transposed(f.sl, f.y_v, Axes);
        stages_[static_cast<std::size_t>(i)] = f;
    }

    EIGEN_ALWAYS_INLINE static Vec load(const double* x) { return Eigen::Map<const Vec>(x); }

    // g = H_{i+1} w_i + h_{i+1} with w_i = B base(i), from H_{i+1} B.
    EIGEN_ALWAYS_INLINE void g_start(const Stage& s, const RhcStages& st, int i, const Vec& hp, const Vec& hv, Vec& gp, Vec& gv) const {
        const Vec kr = load(st.base + i * Axes);
        gp = hp + (s.hb_p.matrix() * kr.matrix()).array();
        gv = hv + (s.hb_v.matrix() * kr.matrix()).array();
    }

    // h_i = A^T (I - H B G^-1 B^T) g - tau_i, g = H_{i+1} w_i + h_{i+1}; h arrives as h_{i+1}.
    EIGEN_ALWAYS_INLINE void h_step(const Stage& s, const RhcStages& st, int i, Vec& hp, Vec& hv) const {
        Vec gp, gv;
        g_start(s, st, i, hp, hv, gp, gv);
        Vec c = bp_ * gp + bv_ * gv;  // B^T g, then D^-1 L^-1 B^T g
        solve_unit_lower(s.sl, c, Axes);
        c *= s.inv_d;
        gp -= (s.y_p.matrix() * c.matrix()).array();
        gv -= (s.y_v.matrix() * c.matrix()).array();
        hp = a11_ * gp + a21_ * gv - load(st.target + i * Axes);
        hv = a12_ * gp + a22_ * gv;
    }

    EIGEN_ALWAYS_INLINE static void factor(const Blk& g, Blk& sl, Vec& inv_d) {
        ldlt_factor_by_minors<Axes>(g, sl, inv_d);
    }

    // Both recursions from the terminal stage down; h arrives as h_N, gp/gv leave as
    // H_1 w_0 + h_1, and the stage factors and H_1 are kept.
    void recursion(const RhcStages& st, Vec& hp, Vec& hv, Vec& gp, Vec& gv) {
        if constexpr (Axes == 3)
            recursion_unique(st, hp, hv, gp, gv);
        else
            recursion_blocks(st, hp, hv, gp, gv);
    }

    // Three axes: 3 x 3 blocks do not fill SIMD registers, so the arithmetic is scalar and
    // its amount is what counts. H is kept as its 21 distinct entries (the upper triangles of
    // Hpp and Hvv, all of Hpv; Hvp(i, j) = Hpv(j, i)), and only those are computed: about
    // half the operations of the full blocks.
    void recursion_unique(const RhcStages& st, Vec& hp, Vec& hv, Vec& gp, Vec& gv) {
        static_assert(Axes == 3);
        const int N = m_.horizon;
        const RhcCost::PositionWeight running = m_.cost.stage(false), terminal = m_.cost.stage(true);
        constexpr int kUpper[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};  // (i, j) -> upper-triangle slot
        double pp[6], vv[6], pv[9];
        auto terminal_t = load(st.tangent + N * Axes);
        for (int i = 0; i < 3; ++i)
            for (int j = i; j < 3; ++j) {
                pp[kUpper[i][j]] =
                    terminal.identity * (i == j ? 1.0 : 0.0) + terminal.tangent * terminal_t[i] * terminal_t[j];
                vv[kUpper[i][j]] = 0.0;
            }
        for (double& x : pv) x = 0.0;
        for (int i = N - 1; i >= 0; --i) {
            Stage f;
            // G = R + B^T H B (lower triangle), its factors.
            Blk g;
            for (int r = 0; r < 3; ++r)
                for (int c = 0; c <= r; ++c) {
                    const int u = kUpper[c][r];
                    g(r, c) = (g_[0](r, c) * pp[u] + g_[3](r, c) * vv[u]) +
                              (g_[1](r, c) * pv[r * 3 + c] + g_[2](r, c) * pv[c * 3 + r]);
                }
            for (int r = 0; r < 3; ++r) g(r, r) += r_[r];
            factor(g, f.sl, f.inv_d);
            // H B, then Y = H B L^-T.
            for (int r = 0; r < 3; ++r)
                for (int c = 0; c < 3; ++c) {
                    f.hb_p(r, c) = pp[kUpper[r < c ? r : c][r < c ? c : r]] * bp_[c] + pv[r * 3 + c] * bv_[c];
                    f.hb_v(r, c) = pv[c * 3 + r] * bp_[c] + vv[kUpper[r < c ? r : c][r < c ? c : r]] * bv_[c];
                }
            keep_stage(f, i);
            if (i == 0) {
                for (int r = 0; r < 3; ++r)
                    for (int c = 0; c < 3; ++c) {
                        const int u = kUpper[r < c ? r : c][r < c ? c : r];
                        h1_pp_(r, c) = pp[u];
                        h1_vv_(r, c) = vv[u];
                        h1_pv_(r, c) = pv[r * 3 + c];
                        h1_vp_(c, r) = pv[r * 3 + c];
                    }
                g_start(f, st, 0, hp, hv, gp, gv);
                break;
            }
            h_step(f, st, i, hp, hv);
            // P = H - Y D^-1 Y^T on the distinct entries.
            for (int k = 0; k < 3; ++k) {
                const double d = f.inv_d[k];
                double zp[3], zv[3];
                for (int r = 0; r < 3; ++r) {
                    zp[r] = d * f.y_p(r, k);
                    zv[r] = d * f.y_v(r, k);
                }
                for (int r = 0; r < 3; ++r) {
                    for (int c = r; c < 3; ++c) {
                        pp[kUpper[r][c]] -= zp[r] * f.y_p(c, k);
                        vv[kUpper[r][c]] -= zv[r] * f.y_v(c, k);
                    }
                    for (int c = 0; c < 3; ++c) pv[r * 3 + c] -= zp[r] * f.y_v(c, k);
                }
            }
            // H_i = A^T P A + a I + b t t^T on the distinct entries.
            const Vec t = load(st.tangent + i * Axes);
            double npp[6], nvv[6], npv[9];
            for (int r = 0; r < 3; ++r) {
                for (int c = r; c < 3; ++c) {
                    const int u = kUpper[r][c];
                    const double a = pp[u], b = vv[u], x = pv[r * 3 + c], y = pv[c * 3 + r];
                    npp[u] = ((tpp_[0](r, c) * a + tpp_[3](r, c) * b) + (tpp_[1](r, c) * x + tpp_[2](r, c) * y)) +
                             (running.identity * (r == c ? 1.0 : 0.0) + running.tangent * t[r] * t[c]);
                    nvv[u] = (tvv_[0](r, c) * a + tvv_[3](r, c) * b) + (tvv_[1](r, c) * x + tvv_[2](r, c) * y);
                }
                for (int c = 0; c < 3; ++c) {
                    const int u = kUpper[r < c ? r : c][r < c ? c : r];
                    npv[r * 3 + c] = (tpv_[0](r, c) * pp[u] + tpv_[3](r, c) * vv[u]) +
                                     (tpv_[1](r, c) * pv[r * 3 + c] + tpv_[2](r, c) * pv[c * 3 + r]);
                }
            }
            for (int u = 0; u < 6; ++u) {
                pp[u] = npp[u];
                vv[u] = nvv[u];
            }
            for (int u = 0; u < 9; ++u) pv[u] = npv[u];
        }
    }

    void recursion_blocks(const RhcStages& st, Vec& hp, Vec& hv, Vec& gp, Vec& gv) {
        const int N = m_.horizon;
        const RhcCost::PositionWeight running = m_.cost.stage(false);
        // Terminal H_N = a I + b t t^T on the positions.
        // Hvp is carried along with Hpv (each the other's exact transpose) rather than
        // transposed: an Eigen expression with a transpose in it is evaluated scalar by scalar.
        Blk hpp = stage_weight(st.tangent, N, m_.cost.stage(true)), hpv = Blk::Zero(), hvp = Blk::Zero(), hvv = Blk::Zero();
        // Summed as (Hpp term + Hvv term) + (Hpv term + Hvp term): the two pairs are each exactly
        // symmetric (the mirror images of the Hpv and Hvp terms are each other), so the blocks
        // are too, and the sum's latency is two additions instead of three.
        auto congruence = [&](const Coeffs& k) { return (k[0] * hpp + k[3] * hvv) + (k[1] * hpv + k[2] * hvp); };
        for (int i = N - 1; i >= 0; --i) {
            Stage f;
            // G = R + B^T H B, its factors, H B and Y = H B L^-T.
            const Blk g = congruence(g_) + r_diag_;
            factor(g, f.sl, f.inv_d);
            f.hb_p = hpp * bp_cols_ + hpv * bv_cols_;
            f.hb_v = hvp * bp_cols_ + hvv * bv_cols_;
            keep_stage(f, i);
            if (i == 0) {
                h1_pp_ = hpp;
                h1_pv_ = hpv;
                h1_vp_ = hvp;
                h1_vv_ = hvv;
                g_start(f, st, 0, hp, hv, gp, gv);
                break;
            }
            h_step(f, st, i, hp, hv);
            // P = H - Y D^-1 Y^T, then H_i = A^T P A + a I + b t t^T.
            downdate(f.y_p, f.y_v, f.inv_d, hpp, hpv, hvp, hvv);
            const Blk tpp = congruence(tpp_) + stage_weight(st.tangent, i, running);
            const Blk tpv = congruence(tpv_), tvp = congruence(tvp_), tvv = congruence(tvv_);
            hpp = tpp;
            hpv = tpv;
            hvp = tvp;
            hvv = tvv;
        }
    }

    // H -= Y D^-1 Y^T over the blocks, one exactly symmetric rank-1 term per input.
    EIGEN_ALWAYS_INLINE static void downdate(const Blk& yp, const Blk& yv, const Vec& inv_d, Blk& hpp, Blk& hpv, Blk& hvp, Blk& hvv) {
        for (int k = 0; k < Axes; ++k) {
            const auto zpk = yp.col(k).matrix(), zvk = yv.col(k).matrix();
            hpp -= inv_d[k] * (zpk * zpk.transpose()).array();
            hpv -= inv_d[k] * (zpk * zvk.transpose()).array();
            hvp -= inv_d[k] * (zvk * zpk.transpose()).array();
            hvv -= inv_d[k] * (zvk * zvk.transpose()).array();
        }
    }

    // a I + b t_i t_i^T, exactly symmetric.
    EIGEN_ALWAYS_INLINE Blk stage_weight(const double* tangents, int i, const RhcCost::PositionWeight& w) const {
        const Vec t = load(tangents + i * Axes);
        return w.identity * eye_ + w.tangent * (t.matrix() * t.matrix().transpose()).array();
    }

    RhcModel m_;
    Vec a11_, a12_, a21_, a22_, bp_, bv_, r_;
    // Coefficients of the block congruences, applied to (Hpp, Hpv, Hvp, Hvv): G - R = B^T H B
    // (g_) and the blocks of A^T P A (tpp_ .. tvv_).
    // bp_cols_ = 1 bp^T scales columns (H B); r_diag_ = R; eye_ = I.
    Coeffs g_, tpp_, tpv_, tvp_, tvv_;
    Blk eye_, bp_cols_, bv_cols_, r_diag_;
    std::vector<Stage> stages_;
    Blk h1_pp_, h1_pv_, h1_vp_, h1_vv_;
    // The gains of build_gains() for the kept factors (gain_r_[0..N-1], gain_d_[1..N]).
    Mat gain_xp_, gain_xv_;
    std::vector<Mat> gain_r_, gain_d_;
    bool gains_valid_ = false;
    std::vector<double> t_cache_;
    bool cache_valid_ = false;
};

}  // namespace contourlab::detail
