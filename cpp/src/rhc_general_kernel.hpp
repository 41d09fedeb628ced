#pragma once
/// @file rhc_general_kernel.hpp
/// Internal: the RHC's backward Riccati recursion (docs/design.md section 5.3) for any
/// number of axes, with or without integral action, the model's structure exploited.
///
/// With the states ordered by kind (rhc_model.hpp), products with A and B are row and column
/// scalings, O(n q) instead of O(n^2 q), and G = R + B^T H B costs O(q^2). Each stage's
/// position Hessian is a I + b t t^T (rhc_cost.hpp). G = L D L^T (unit L, no square roots)
/// and Y = H B L^-T turn the downdate H B G^-1 B^T H into Y D^-1 Y^T, a symmetric rank-q
/// update:
///   H_i = A^T (H_{i+1} - Y D^-1 Y^T) A + C_i^T W_i C_i.
/// H stays exactly symmetric however long the horizon (its lower triangle is mirrored).
///
/// Everything H_i depends on is fixed at reset() except the stage tangents t(1..N). The
/// factors of each stage (L, 1/D, H B, Y, H_1) are kept, and when the next step's tangents
/// are bit for bit the same (a straight move) only the O(N n q) vector recursion for h runs.
///
/// Axes is the number of axes as a compile-time constant or Eigen::Dynamic (any count up to
/// kMaxAxes); Integral adds the integrator states.

#include <cstring>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "rhc_model.hpp"
#include "small_solvers.hpp"

namespace contourlab::detail {

template <int Axes, bool Integral>
class RhcKernel final : public RhcKernelBase {
    static constexpr int kAxesMax = Axes == Eigen::Dynamic ? kMaxAxes : Axes;
    static constexpr int kBlocks = Integral ? 3 : 2;
    static constexpr int kN = Axes == Eigen::Dynamic ? Eigen::Dynamic : kBlocks * Axes;
    static constexpr int kNMax = kBlocks * kAxesMax;

    using QVec = Eigen::Matrix<double, Axes, 1, 0, kAxesMax, 1>;
    using QMat = Eigen::Matrix<double, Axes, Axes, 0, kAxesMax, kAxesMax>;
    using NVec = Eigen::Matrix<double, kN, 1, 0, kNMax, 1>;
    using NMat = Eigen::Matrix<double, kN, kN, 0, kNMax, kNMax>;
    using NQMat = Eigen::Matrix<double, kN, Axes, 0, kNMax, kAxesMax>;

public:
    explicit RhcKernel(const RhcModel& model) : m_(model), q_(model.axes), n_(kBlocks * model.axes) {
        for (auto [dst, src] : {std::pair{&a11_, &model.a11}, {&a12_, &model.a12}, {&a21_, &model.a21},
                                {&a22_, &model.a22}, {&bp_, &model.bp}, {&bv_, &model.bv}, {&r_, &model.r}})
            *dst = src->head(q_);
        const auto N = static_cast<std::size_t>(model.horizon);
        unit_l_.assign(N, QMat::Zero(q_, q_));
        inv_d_.assign(N, QVec::Zero(q_));
        hb_.assign(N, NQMat::Zero(n_, q_));
        y_.assign(N, NQMat::Zero(n_, q_));
        if constexpr (Integral) hz_.assign(N, NQMat::Zero(n_, q_));
        t_cache_.assign(static_cast<std::size_t>(model.horizon + 1) * static_cast<std::size_t>(q_), 0.0);
        // Every temporary sized once, so that nothing in solve() allocates (Dynamic case).
        h1_.setZero(n_, n_);
        for (NVec* v : {&hv_, &g_, &x1_}) v->setZero(n_);
        for (QVec* v : {&qa_, &qc_}) v->setZero(q_);
    }

    void solve(const RhcStages& st, const AxisVector& position, const AxisVector& velocity, const AxisVector& z,
               AxisVector& u) override {
        const int q = nq();
        const int N = m_.horizon;
        const Eigen::Map<const QVec> p(position.data(), q), v(velocity.data(), q);
        // H_1..H_N depend on t(1..N) alone (stage 0's tangent only enters h and A_0).
        const std::size_t stage_bytes = static_cast<std::size_t>(q) * sizeof(double);
        if (!cache_valid_ ||
            std::memcmp(t_cache_.data() + q, st.tangent + q, static_cast<std::size_t>(N) * stage_bytes) != 0) {
            riccati(st.tangent);
            std::memcpy(t_cache_.data(), st.tangent, static_cast<std::size_t>(N + 1) * stage_bytes);
            cache_valid_ = true;
        }

        // Terminal h_N = -tau_N on the positions.
        hv_.setZero(n_);
        seg(hv_, 0) = -row(st.target, N);
        for (int i = N - 1; i >= 0; --i) {
            const std::size_t si = static_cast<std::size_t>(i);
            // g = H_{i+1} w_i + h_{i+1}, w_i = B base(i) (+ Ts d_i on z), from the kept H B.
            g_ = hv_;
            g_.noalias() += hb_[si] * row(st.base, i);
            if constexpr (Integral) {
                qc_ = m_.ts * row(st.offset, i);
                g_.noalias() += hz_[si] * qc_;
            }
            if (i == 0) break;
            // g -= H B G^-1 B^T g = Y D^-1 L^-1 B^T g.
            qc_ = bp_.cwiseProduct(seg(g_, 0)) + bv_.cwiseProduct(seg(g_, 1));
            solve_unit_lower(unit_l_[si], qc_, q);
            qc_ = qc_.cwiseProduct(inv_d_[si]);
            g_.noalias() -= y_[si] * qc_;
            // h_i = A_i^T g - tau_i.
            seg(hv_, 0) = a11_.cwiseProduct(seg(g_, 0)) + a21_.cwiseProduct(seg(g_, 1)) - row(st.target, i);
            seg(hv_, 1) = a12_.cwiseProduct(seg(g_, 0)) + a22_.cwiseProduct(seg(g_, 1));
            if constexpr (Integral) {
                // Tm^T g_z = -Ts M_i g_z.
                const auto t = row(st.tangent, i);
                const auto gz = seg(g_, 2);
                seg(hv_, 0) -= m_.ts * (gz - t * t.dot(gz));
                seg(hv_, 2) = gz;
            }
        }

        // u(k) = -G_0^-1 B^T (H_1 (A_0 x + w_0) + h_1); g holds H_1 w_0 + h_1.
        seg(x1_, 0) = a11_.cwiseProduct(p) + a12_.cwiseProduct(v);
        seg(x1_, 1) = a21_.cwiseProduct(p) + a22_.cwiseProduct(v);
        if constexpr (Integral) {
            const auto t = row(st.tangent, 0);
            seg(x1_, 2) = Eigen::Map<const QVec>(z.data(), q) - m_.ts * (p - t * t.dot(p));
        }
        g_.noalias() += h1_ * x1_;
        qc_ = bp_.cwiseProduct(seg(g_, 0)) + bv_.cwiseProduct(seg(g_, 1));
        solve_unit_lower(unit_l_[0], qc_, q);
        qc_ = qc_.cwiseProduct(inv_d_[0]);
        solve_unit_lower_transposed(unit_l_[0], qc_, q);
        for (int a = 0; a < q; ++a) u[a] = -qc_[a];
    }

    void first_stage_hessian(AxisMatrix& g) const override {
        g.resize(q_, q_);
        ldlt_product(unit_l_[0], inv_d_[0], g, q_);
    }

private:
    // The axis count, a compile-time constant where Axes is fixed (so loops unroll).
    int nq() const {
        if constexpr (Axes == Eigen::Dynamic)
            return q_;
        else
            return Axes;
    }
    int nn() const { return kBlocks * nq(); }

    // q-sized pieces with compile-time sizes where Axes is fixed: block b is 0 (positions),
    // 1 (velocities), 2 (integrators).
    template <class M>
    auto cols(M& m, int b) const { return m.template middleCols<Axes>(b * nq(), nq()); }
    template <class M>
    auto rows(M& m, int b) const { return m.template middleRows<Axes>(b * nq(), nq()); }
    template <class M>
    auto blk(M& m, int r, int c) const { return m.template block<Axes, Axes>(r * nq(), c * nq(), nq(), nq()); }
    template <class V>
    auto seg(V& v, int b) const { return v.template segment<Axes>(b * nq(), nq()); }

    // Row i of a stage array.
    Eigen::Map<const QVec> row(const double* data, int i) const {
        return Eigen::Map<const QVec>(data + i * nq(), nq());
    }

    // The matrix recursion H_N .. H_1 and each stage's factors. The loop-carried matrices
    // are locals, so that for fixed Axes they can live in registers: the recursion is a
    // latency chain, and a round trip through memory would sit on it.
    void riccati(const double* tangents) {
        const int q = nq(), n = nn();
        const int N = m_.horizon;
        NMat h = NMat::Zero(n, n), ha(n, n);
        NQMat hb(n, q), z(n, q);
        QMat gram(q, q), l = QMat::Zero(q, q);
        QVec inv_d(q);
        add_stage_weight(h, tangents, N, m_.cost.stage(true));
        if constexpr (Integral) blk(h, 2, 2).diagonal().array() += m_.cost.integral;
        for (int i = N - 1; i >= 0; --i) {
            const std::size_t si = static_cast<std::size_t>(i);
            // H B: column scalings of H's position and velocity columns.
            hb.noalias() = cols(h, 0) * bp_.asDiagonal();
            hb.noalias() += cols(h, 1) * bv_.asDiagonal();
            // G = R + B^T H B: row scalings of H B's position and velocity rows.
            gram.noalias() = bp_.asDiagonal() * rows(hb, 0);
            gram.noalias() += bv_.asDiagonal() * rows(hb, 1);
            gram.diagonal() += r_;
            ldlt_factor(gram, l, inv_d, q);
            unit_l_[si] = l;
            inv_d_[si] = inv_d;
            hb_[si] = hb;
            y_[si] = hb;
            right_solve_unit_lower_transposed(l, y_[si], q);
            if constexpr (Integral) hz_[si] = cols(h, 2);
            if (i == 0) {
                h1_ = h;
                break;
            }
            // P = H - Y D^-1 Y^T, then H_i = A^T P A + C_i^T W_i C_i (+ W on z).
            z.noalias() = y_[si] * inv_d.asDiagonal();
            h.noalias() -= z * y_[si].transpose();
            col_transform(h, ha, tangents, i);
            row_transform(ha, h, tangents, i);
            add_stage_weight(h, tangents, i, m_.cost.stage(false));
            if constexpr (Integral) blk(h, 2, 2).diagonal().array() += m_.cost.integral;
            // The lower triangle from the upper, for exact symmetry.
            for (int c = 0; c < n; ++c)
                for (int r = c + 1; r < n; ++r) h(r, c) = h(c, r);
        }
    }

    // h += a I + b t_i t_i^T on the position block.
    void add_stage_weight(NMat& h, const double* tangents, int i, const RhcCost::PositionWeight& w) const {
        const auto t = row(tangents, i);
        auto hpp = blk(h, 0, 0);
        hpp.noalias() += (w.tangent * t) * t.transpose();
        hpp.diagonal().array() += w.identity;
    }

    // out = in A_i (column operations): out_p = in_p a11 + in_v a21 (+ in_z Tm),
    // out_v = in_p a12 + in_v a22, out_z = in_z.
    void col_transform(const NMat& in, NMat& out, const double* tangents, int i) const {
        cols(out, 0).noalias() = cols(in, 0) * a11_.asDiagonal();
        cols(out, 0).noalias() += cols(in, 1) * a21_.asDiagonal();
        cols(out, 1).noalias() = cols(in, 0) * a12_.asDiagonal();
        cols(out, 1).noalias() += cols(in, 1) * a22_.asDiagonal();
        if constexpr (Integral) {
            // in_z Tm = -Ts in_z (I - t t^T).
            const auto t = row(tangents, i);
            const auto inz = cols(in, 2);
            cols(out, 0) -= m_.ts * inz;
            const NVec inzt = inz * t;
            cols(out, 0).noalias() += (m_.ts * inzt) * t.transpose();
            cols(out, 2) = inz;
        }
    }

    // out = A_i^T in (row operations): out_p = a11 in_p + a21 in_v (+ Tm^T in_z),
    // out_v = a12 in_p + a22 in_v, out_z = in_z.
    template <class M>
    void row_transform(const M& in, M& out, const double* tangents, int i) const {
        rows(out, 0).noalias() = a11_.asDiagonal() * rows(in, 0);
        rows(out, 0).noalias() += a21_.asDiagonal() * rows(in, 1);
        rows(out, 1).noalias() = a12_.asDiagonal() * rows(in, 0);
        rows(out, 1).noalias() += a22_.asDiagonal() * rows(in, 1);
        if constexpr (Integral) {
            // Tm^T in_z = -Ts (I - t t^T) in_z.
            const auto t = row(tangents, i);
            const auto inz = rows(in, 2);
            rows(out, 0) -= m_.ts * inz;
            const Eigen::Matrix<double, 1, M::ColsAtCompileTime, Eigen::RowMajor, 1, M::MaxColsAtCompileTime> tinz =
                t.transpose() * inz;
            rows(out, 0).noalias() += (m_.ts * t) * tinz;
            rows(out, 2) = inz;
        }
    }

    RhcModel m_;
    int q_, n_;
    QVec a11_, a12_, a21_, a22_, bp_, bv_, r_;
    // Per stage i = 0..N-1 of the last full recursion: G_i = L D L^T (unit L, 1/D),
    // H_{i+1} B, Y_i = H_{i+1} B L^-T and H_{i+1}'s integrator columns; and H_1.
    std::vector<QMat> unit_l_;
    std::vector<QVec> inv_d_;
    std::vector<NQMat> hb_, y_, hz_;
    NMat h1_;
    std::vector<double> t_cache_;  // the tangents those factors were made for
    bool cache_valid_ = false;
    // Workspace of solve().
    NVec hv_, g_, x1_;
    QVec qa_, qc_;
};

}  // namespace contourlab::detail
