#pragma once
/// @file rhc_kernel.hpp
/// Internal: the numerical core of RhcController, the backward Riccati recursion of
/// DESIGN.md section 5 with the problem's structure exploited.
///
/// States are ordered by kind, x = [p_1..p_q, v_1..v_q (, z_1..z_q)], so that every matrix
/// of the model is a grid of q x q blocks, and most blocks are diagonal:
///   Abar = [a11 a12; a21 a22] and B = [bp; bv], every block diagonal; with integral action
///   A gains the row [Tm 0 I], Tm = -Ts M(i), and B a zero block.
///   C^T Q C = Q S_p^T M S_p (M = I - t t^T is a symmetric idempotent projector, M^T M = M):
///   a dense q x q block on the positions only; C^T Q d = -Q S_p^T d.
/// Products with A and B are therefore row and column scalings, O(n q) instead of O(n^2 q),
/// and G = R + B^T H B costs O(q^2). G = L D L^T (unit L, no square roots) and
/// Y = H B L^-T turn the downdate H B G^-1 B^T H into Y D^-1 Y^T, a symmetric rank-q update:
///   H_i = A^T (H_{i+1} - Y D^-1 Y^T) A + Q M_i.
/// H stays exactly symmetric, however long the horizon (rounding would otherwise let its two
/// triangles drift apart).
///
/// Everything H_i depends on is fixed at reset() except the stage tangents t(1..N). The
/// factors of each stage (L, 1/D, H B, Y, H_1) are kept, and when the next step's tangents
/// are bit for bit the same (a straight move: every stage on one line) the matrix recursion
/// is skipped: the general kernel runs only the O(N n q) vector recursion for h, the block
/// kernel turns the kept factors into gains once and applies them (see build_gains()).
///
/// RhcKernel<Q, Integral> is the general form: Q is the number of axes as a compile-time
/// constant or Eigen::Dynamic (any q up to kMaxAxes); Integral adds the integrator states.
/// RhcBlockKernel<Q> is the common case, fixed q and no integral action, written on the
/// q x q blocks themselves (see there).

#include <array>
#include <cmath>
#include <cstring>
#include <vector>

#include <Eigen/Core>

#include "contourlab/types.hpp"

namespace contourlab::detail {

/// Model constants of one controller, per axis (q entries each).
struct RhcModel {
    int q = 0, horizon = 0;
    double ts = 0;
    double q_weight = 0, s_weight = 0, w_weight = 0;  // Q, S (1/mm^2), W (1/(mm^2 s^2))
    AxisVector a11, a12, a21, a22, bp, bv, kp, r;
};

/// One step's inputs: contiguous (N+1) x q row-major arrays, stage 0 being step k.
struct RhcStages {
    const double* reference = nullptr;  // R(i), mm
    const double* tangent = nullptr;    // unit (or zero) t(i)
    const double* point = nullptr;      // linearisation points Rc(i), mm
};

class RhcKernelBase {
public:
    virtual ~RhcKernelBase() = default;
    /// u(k) (V) for the stacked state: positions p (mm), velocities v (mm/s) and, with
    /// integral action, integrators z (mm s).
    virtual void solve(const RhcStages& stages, const AxisVector& p, const AxisVector& v, const AxisVector& z,
                       AxisVector& u) = 0;
};

template <int Q, bool Integral>
class RhcKernel final : public RhcKernelBase {
    static constexpr int kQMax = Q == Eigen::Dynamic ? kMaxAxes : Q;
    static constexpr int kBlocks = Integral ? 3 : 2;
    static constexpr int kN = Q == Eigen::Dynamic ? Eigen::Dynamic : kBlocks * Q;
    static constexpr int kNMax = kBlocks * kQMax;

    using QVec = Eigen::Matrix<double, Q, 1, 0, kQMax, 1>;
    using QMat = Eigen::Matrix<double, Q, Q, 0, kQMax, kQMax>;
    using NVec = Eigen::Matrix<double, kN, 1, 0, kNMax, 1>;
    using NMat = Eigen::Matrix<double, kN, kN, 0, kNMax, kNMax>;
    using NQMat = Eigen::Matrix<double, kN, Q, 0, kNMax, kQMax>;

public:
    explicit RhcKernel(const RhcModel& model) : m_(model), q_(model.q), n_(kBlocks * model.q) {
        for (auto [dst, src] : {std::pair{&a11_, &model.a11}, {&a12_, &model.a12}, {&a21_, &model.a21},
                                {&a22_, &model.a22}, {&bp_, &model.bp}, {&bv_, &model.bv}, {&kp_, &model.kp},
                                {&r_, &model.r}})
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
        for (QVec* v : {&qa_, &qb_, &qc_}) v->setZero(q_);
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

        // Terminal h_N = C_N^T S d_N = -S d_N on the positions.
        hv_.setZero(n_);
        stage_offset(st, N, qa_);
        seg(hv_, 0) = -m_.s_weight * qa_;
        for (int i = N - 1; i >= 0; --i) {
            const std::size_t si = static_cast<std::size_t>(i);
            // g = H_{i+1} w_i + h_{i+1}, w_i = B Kp R(i) (+ Ts d_i on z), from the kept H B.
            qb_ = kp_.cwiseProduct(Eigen::Map<const QVec>(st.reference + i * q, q));
            g_ = hv_;
            g_.noalias() += hb_[si] * qb_;
            stage_offset(st, i, qa_);  // d_i
            if constexpr (Integral) {
                qc_ = m_.ts * qa_;
                g_.noalias() += hz_[si] * qc_;
            }
            if (i == 0) break;
            // g -= H B G^-1 B^T g = Y D^-1 L^-1 B^T g.
            qc_ = bp_.cwiseProduct(seg(g_, 0)) + bv_.cwiseProduct(seg(g_, 1));
            forward(si, qc_);
            qc_ = qc_.cwiseProduct(inv_d_[si]);
            g_.noalias() -= y_[si] * qc_;
            // h_i = A_i^T g + C_i^T Q d_i.
            seg(hv_, 0) = a11_.cwiseProduct(seg(g_, 0)) + a21_.cwiseProduct(seg(g_, 1)) - m_.q_weight * qa_;
            seg(hv_, 1) = a12_.cwiseProduct(seg(g_, 0)) + a22_.cwiseProduct(seg(g_, 1));
            if constexpr (Integral) {
                // Tm^T g_z = -Ts M_i g_z.
                const auto t = tangent(st.tangent, i);
                const auto gz = seg(g_, 2);
                seg(hv_, 0) -= m_.ts * (gz - t * t.dot(gz));
                seg(hv_, 2) = gz;
            }
        }

        // u(k) = -G_0^-1 B^T (H_1 (A_0 x + w_0) + h_1); g holds H_1 w_0 + h_1.
        seg(x1_, 0) = a11_.cwiseProduct(p) + a12_.cwiseProduct(v);
        seg(x1_, 1) = a21_.cwiseProduct(p) + a22_.cwiseProduct(v);
        if constexpr (Integral) {
            const auto t = tangent(st.tangent, 0);
            seg(x1_, 2) = Eigen::Map<const QVec>(z.data(), q) - m_.ts * (p - t * t.dot(p));
        }
        g_.noalias() += h1_ * x1_;
        qc_ = bp_.cwiseProduct(seg(g_, 0)) + bv_.cwiseProduct(seg(g_, 1));
        forward(0, qc_);
        qc_ = qc_.cwiseProduct(inv_d_[0]);
        backward(0, qc_);
        for (int a = 0; a < q; ++a) u[a] = -qc_[a];
    }

private:
    // The axis count, a compile-time constant where Q is fixed (so loops unroll).
    int nq() const {
        if constexpr (Q == Eigen::Dynamic)
            return q_;
        else
            return Q;
    }
    int nn() const { return kBlocks * nq(); }

    // q-sized pieces with compile-time sizes where Q is fixed: block b is 0 (positions),
    // 1 (velocities), 2 (integrators).
    template <class M>
    auto cols(M& m, int b) const { return m.template middleCols<Q>(b * nq(), nq()); }
    template <class M>
    auto rows(M& m, int b) const { return m.template middleRows<Q>(b * nq(), nq()); }
    template <class M>
    auto blk(M& m, int r, int c) const { return m.template block<Q, Q>(r * nq(), c * nq(), nq(), nq()); }
    template <class V>
    auto seg(V& v, int b) const { return v.template segment<Q>(b * nq(), nq()); }

    Eigen::Map<const QVec> tangent(const double* tangents, int i) const {
        return Eigen::Map<const QVec>(tangents + i * nq(), nq());
    }

    // d_i = M_i Rc(i) = Rc - t (t . Rc).
    void stage_offset(const RhcStages& st, int i, QVec& d) const {
        const Eigen::Map<const QVec> rc(st.point + i * nq(), nq());
        const auto t = tangent(st.tangent, i);
        d = rc - t * t.dot(rc);
    }

    // x <- L_i^-1 x and x <- L_i^-T x, L_i unit lower triangular.
    void forward(std::size_t i, QVec& x) const {
        const QMat& l = unit_l_[i];
        for (int j = 1; j < nq(); ++j)
            for (int k = 0; k < j; ++k) x[j] -= l(j, k) * x[k];
    }
    void backward(std::size_t i, QVec& x) const {
        const QMat& l = unit_l_[i];
        for (int j = nq() - 2; j >= 0; --j)
            for (int k = j + 1; k < nq(); ++k) x[j] -= l(k, j) * x[k];
    }

    // m <- m L^-T (columns: m_j -= sum_{k<j} l_jk m_k), L unit lower triangular.
    void right_solve(const QMat& l, NQMat& m) const {
        for (int j = 1; j < nq(); ++j)
            for (int k = 0; k < j; ++k) m.col(j) -= l(j, k) * m.col(k);
    }

    // The matrix recursion H_N .. H_1 and each stage's factors. The loop-carried matrices
    // are locals, so that for fixed Q they can live in registers: the recursion is a
    // latency chain, and a round trip through memory (with the store-forwarding stalls of
    // scalar writes read back as vectors) would sit on it.
    void riccati(const double* tangents) {
        const int q = nq(), n = nn();
        const int N = m_.horizon;
        NMat h = NMat::Zero(n, n), ha(n, n);
        NQMat hb(n, q), z(n, q);
        QMat gram(q, q), l(q, q);
        QVec inv_d(q);
        // Terminal H_N = S M_N on the positions (+ W on the integrators).
        add_projector(h, tangents, N, m_.s_weight);
        if constexpr (Integral) blk(h, 2, 2).diagonal().array() += m_.w_weight;
        for (int i = N - 1; i >= 0; --i) {
            const std::size_t si = static_cast<std::size_t>(i);
            // H B: column scalings of H's position and velocity columns.
            hb.noalias() = cols(h, 0) * bp_.asDiagonal();
            hb.noalias() += cols(h, 1) * bv_.asDiagonal();
            // G = R + B^T H B: row scalings of H B's position and velocity rows.
            gram.noalias() = bp_.asDiagonal() * rows(hb, 0);
            gram.noalias() += bv_.asDiagonal() * rows(hb, 1);
            gram.diagonal() += r_;
            factor(gram, l, inv_d);
            unit_l_[si] = l;
            inv_d_[si] = inv_d;
            hb_[si] = hb;
            y_[si] = hb;
            right_solve(l, y_[si]);
            if constexpr (Integral) hz_[si] = cols(h, 2);
            if (i == 0) {
                h1_ = h;
                break;
            }
            // P = H - Y D^-1 Y^T, then H_i = A^T P A + Q M_i (+ W).
            z.noalias() = y_[si] * inv_d.asDiagonal();
            h.noalias() -= z * y_[si].transpose();
            col_transform(h, ha, tangents, i);
            row_transform(ha, h, tangents, i);
            add_projector(h, tangents, i, m_.q_weight);
            if constexpr (Integral) blk(h, 2, 2).diagonal().array() += m_.w_weight;
            // The lower triangle from the upper, for exact symmetry.
            for (int c = 0; c < n; ++c)
                for (int r = c + 1; r < n; ++r) h(r, c) = h(c, r);
        }
    }

    // G = L D L^T, L unit lower triangular, inv = 1/D. G = R + B^T H B with R > 0 and
    // H >= 0 is positive definite; a vanishing pivot leaves inf/NaN, which the simulation
    // reports as a non-finite command.
    void factor(const QMat& g, QMat& l, QVec& inv) const {
        const int q = nq();
        QVec d(q);
        for (int j = 0; j < q; ++j) {
            double dj = g(j, j);
            for (int k = 0; k < j; ++k) dj -= l(j, k) * l(j, k) * d[k];
            d[j] = dj;
            inv[j] = 1.0 / dj;
            l(j, j) = 1.0;
            for (int r = j + 1; r < q; ++r) {
                double s = g(r, j);
                for (int k = 0; k < j; ++k) s -= l(r, k) * l(j, k) * d[k];
                l(r, j) = s * inv[j];
                l(j, r) = 0.0;
            }
        }
    }

    // h += weight (I - t_i t_i^T) on the position block.
    void add_projector(NMat& h, const double* tangents, int i, double weight) const {
        const auto t = tangent(tangents, i);
        auto hpp = blk(h, 0, 0);
        hpp.noalias() -= (weight * t) * t.transpose();
        hpp.diagonal().array() += weight;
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
            const auto t = tangent(tangents, i);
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
            const auto t = tangent(tangents, i);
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
    QVec a11_, a12_, a21_, a22_, bp_, bv_, kp_, r_;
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
    QVec qa_, qb_, qc_;
};

/// The common case, fixed Q (1 to 3) and no integral action, on the q x q blocks of
/// H = [Hpp Hpv; Hvp Hvv] (Hpp, Hvv symmetric, Hvp = Hpv^T) as arrays. With every block of
/// A and B diagonal, each block of A^T P A and of B^T H B is a sum of four element-wise
/// products of the blocks with constant outer products of the model's diagonals (made once,
/// at construction): no matrix product is left in the matrix recursion but the rank-q
/// downdate. The sums are exactly symmetric without mirroring: the coefficient of the
/// (i, j) entry of Hpp is a_i a_j, the Hpv and Hvp terms are summed as a pair, and each
/// downdate term is d_k (y y^T). The pivots of G = L D L^T come from its leading principal minors, so that
/// their divisions run side by side instead of one after the other on the recursion's
/// latency chain. The vector recursion for h runs in the same loop, in the matrix
/// recursion's shadow.
template <int Q>
class RhcBlockKernel final : public RhcKernelBase {
    static_assert(Q >= 1 && Q <= 3, "RhcBlockKernel is written for 1 to 3 axes");
    using Blk = Eigen::Array<double, Q, Q>;
    using Vec = Eigen::Array<double, Q, 1>;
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
                                {&a22_, &model.a22}, {&bp_, &model.bp}, {&bv_, &model.bv}, {&kp_, &model.kp},
                                {&r_, &model.r}})
            *dst = load(src->data());
        auto outer = [](const Vec& a, const Vec& b) { return Blk(a.matrix() * b.matrix().transpose()); };
        const Vec ones = Vec::Ones();
        eye_ = Blk(Eigen::Matrix<double, Q, Q>::Identity());
        // Block (r, c) of a congruence X^T H Y with diagonal blocks: the sum over s, t of
        // (x_sr x_tc^T) o H_st; each coefficient array is one such outer product.
        g_ = {outer(bp_, bp_), outer(bp_, bv_), outer(bv_, bp_), outer(bv_, bv_)};
        tpp_ = {outer(a11_, a11_), outer(a11_, a21_), outer(a21_, a11_), outer(a21_, a21_)};
        tpv_ = {outer(a11_, a12_), outer(a11_, a22_), outer(a21_, a12_), outer(a21_, a22_)};
        tvp_ = {outer(a12_, a11_), outer(a12_, a21_), outer(a22_, a11_), outer(a22_, a21_)};
        tvv_ = {outer(a12_, a12_), outer(a12_, a22_), outer(a22_, a12_), outer(a22_, a22_)};
        bp_cols_ = outer(ones, bp_);
        bv_cols_ = outer(ones, bv_);
        r_diag_ = Blk(Eigen::Matrix<double, Q, Q>(r_.matrix().asDiagonal()));
        stages_.resize(static_cast<std::size_t>(model.horizon));  // written before first read
        gain_r_.resize(static_cast<std::size_t>(model.horizon + 1));
        gain_d_.resize(static_cast<std::size_t>(model.horizon + 1));
        t_cache_.assign(static_cast<std::size_t>(model.horizon + 1) * Q, 0.0);
    }

    void solve(const RhcStages& st, const AxisVector& position, const AxisVector& velocity, const AxisVector&,
               AxisVector& u) override {
        const int N = m_.horizon;
        constexpr std::size_t stage_bytes = Q * sizeof(double);
        Vec hp, hv, gp = Vec::Zero(), gv = Vec::Zero();  // gp, gv: set by both branches below
        // Terminal h_N = C_N^T S d_N = -S d_N on the positions.
        hp = -m_.s_weight * offset(st, N);
        hv.setZero();
        if (!cache_valid_ ||
            std::memcmp(t_cache_.data() + Q, st.tangent + Q, static_cast<std::size_t>(N) * stage_bytes) != 0) {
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
        forward(s0.sl, c);
        c *= s0.inv_d;
        // c <- L^-T c.
        for (int j = Q - 2; j >= 0; --j)
            for (int k = j + 1; k < Q; ++k) c[j] -= s0.sl(k, j) * c[k];
        for (int a = 0; a < Q; ++a) u[a] = -c[a];
    }

private:
    using Mat = Eigen::Matrix<double, Q, Q>;

    // With the factors fixed, u is linear in the state and the stage data:
    //   u = Kx_p p + Kx_v v + sum_{i<N} Kr_i (Kp o R(i)) + sum_{i>=1} Kd_i d_i.
    // Unrolling the h recursion, h_i = F_i (h_{i+1} + H_{i+1} B Kp R(i)) - Q S_p^T d_i with
    // F_i = A^T (I - Y_i D_i^-1 L_i^-1 B^T), and u = K (H_1 (A_0 x + w_0) + h_1) with
    // K = -G_0^-1 B^T, gives the gains through Gamma_1 = K, Gamma_{i+1} = Gamma_i F_i:
    //   Kr_0 = K H_1 B, Kr_i = Gamma_{i+1} H_{i+1} B, Kd_i = -Q Gamma_i S_p^T, Kd_N = -S Gamma_N S_p^T.
    // Applying them is a sum of independent small products instead of the recursion's chain.
    void build_gains() {
        const int N = m_.horizon;
        const Stage& s0 = stages_[0];
        // G_0^-1 = L^-T D^-1 L^-1, column by column.
        Mat ginv;
        for (int j = 0; j < Q; ++j) {
            Vec e = Vec::Zero();
            e[j] = 1.0;
            forward(s0.sl, e);
            e *= s0.inv_d;
            for (int r = Q - 2; r >= 0; --r)
                for (int k = r + 1; k < Q; ++k) e[r] -= s0.sl(k, r) * e[k];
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
            gain_d_[static_cast<std::size_t>(i)] = -m_.q_weight * gp;
            // X = Gamma A^T, then Gamma F_i = X - (X Y) D^-1 L^-1 B^T.
            const Mat xp = gp * a11_.matrix().asDiagonal() + gv * a12_.matrix().asDiagonal();
            const Mat xv = gp * a21_.matrix().asDiagonal() + gv * a22_.matrix().asDiagonal();
            Mat w = (xp * s.y_p.matrix() + xv * s.y_v.matrix()) * s.inv_d.matrix().asDiagonal();
            // w <- w L^-1 (unit lower L): columns from the last.
            for (int j = Q - 2; j >= 0; --j)
                for (int k = j + 1; k < Q; ++k) w.col(j) -= s.sl(k, j) * w.col(k);
            gp = xp - w * bp_.matrix().asDiagonal();
            gv = xv - w * bv_.matrix().asDiagonal();
            gain_r_[static_cast<std::size_t>(i)] = gp * s.hb_p.matrix() + gv * s.hb_v.matrix();
        }
        gain_d_[static_cast<std::size_t>(N)] = -m_.s_weight * gp;
        gains_valid_ = true;
    }

    void apply_gains(const RhcStages& st, const AxisVector& position, const AxisVector& velocity,
                     AxisVector& u) const {
        const int N = m_.horizon;
        const Vec p = load(position.data()), v = load(velocity.data());
        Eigen::Matrix<double, Q, 1> acc = gain_xp_ * p.matrix() + gain_xv_ * v.matrix();
        Eigen::Matrix<double, Q, 1> acc2 = Eigen::Matrix<double, Q, 1>::Zero();
        for (int i = 0; i < N; ++i) {
            acc.noalias() += gain_r_[static_cast<std::size_t>(i)] * (kp_ * load(st.reference + i * Q)).matrix();
            acc2.noalias() += gain_d_[static_cast<std::size_t>(i + 1)] * offset(st, i + 1).matrix();
        }
        for (int a = 0; a < Q; ++a) u[a] = acc[a] + acc2[a];
    }

    // Everything called from the recursion's loop is inlined: a call would push the
    // loop-carried blocks through memory.
    EIGEN_ALWAYS_INLINE static Vec load(const double* x) { return Eigen::Map<const Vec>(x); }

    // d_i = M_i Rc(i) = Rc - t (t . Rc).
    EIGEN_ALWAYS_INLINE Vec offset(const RhcStages& st, int i) const {
        const Vec rc = load(st.point + i * Q), t = load(st.tangent + i * Q);
        return rc - t * (t * rc).sum();
    }

    // x <- L^-1 x, by whole columns of the strictly lower part.
    EIGEN_ALWAYS_INLINE static void forward(const Blk& sl, Vec& x) {
        for (int k = 0; k + 1 < Q; ++k) x -= sl.col(k) * x[k];
    }
    // m <- m L^-T, column by column.
    EIGEN_ALWAYS_INLINE static void right_solve(const Blk& sl, Blk& m) {
        for (int j = 1; j < Q; ++j)
            for (int k = 0; k < j; ++k) m.col(j) -= sl(j, k) * m.col(k);
    }

    // g = H_{i+1} w_i + h_{i+1} with w_i = B Kp R(i), from H_{i+1} B.
    EIGEN_ALWAYS_INLINE void g_start(const Stage& s, const RhcStages& st, int i, const Vec& hp, const Vec& hv, Vec& gp, Vec& gv) const {
        const Vec kr = kp_ * load(st.reference + i * Q);
        gp = hp + (s.hb_p.matrix() * kr.matrix()).array();
        gv = hv + (s.hb_v.matrix() * kr.matrix()).array();
    }

    // h_i = A^T (I - H B G^-1 B^T) g - Q d_i, g = H_{i+1} w_i + h_{i+1}; h arrives as h_{i+1}.
    EIGEN_ALWAYS_INLINE void h_step(const Stage& s, const RhcStages& st, int i, Vec& hp, Vec& hv) const {
        Vec gp, gv;
        g_start(s, st, i, hp, hv, gp, gv);
        Vec c = bp_ * gp + bv_ * gv;  // B^T g, then D^-1 L^-1 B^T g
        forward(s.sl, c);
        c *= s.inv_d;
        gp -= (s.y_p.matrix() * c.matrix()).array();
        gv -= (s.y_v.matrix() * c.matrix()).array();
        hp = a11_ * gp + a21_ * gv - m_.q_weight * offset(st, i);
        hv = a12_ * gp + a22_ * gv;
    }

    // G = L D L^T from the leading principal minors D_j of G: d_j = D_j / D_{j-1}.
    EIGEN_ALWAYS_INLINE static void factor(const Blk& g, Blk& sl, Vec& inv_d) {
        if constexpr (Q == 1) {
            sl.setZero();
            inv_d[0] = 1.0 / g(0, 0);
        } else if constexpr (Q == 2) {
            const double det = g(0, 0) * g(1, 1) - g(1, 0) * g(1, 0);
            const double i0 = 1.0 / g(0, 0), idet = 1.0 / det;
            sl << 0.0, 0.0, g(1, 0) * i0, 0.0;  // comma order is row-major
            inv_d = Vec(i0, g(0, 0) * idet);
        } else {
            const double m01 = g(0, 0) * g(1, 1) - g(1, 0) * g(1, 0);
            const double c0 = g(1, 1) * g(2, 2) - g(2, 1) * g(2, 1);
            const double c1 = g(1, 0) * g(2, 2) - g(2, 1) * g(2, 0);
            const double c2 = g(1, 0) * g(2, 1) - g(1, 1) * g(2, 0);
            const double det = g(0, 0) * c0 - g(1, 0) * c1 + g(2, 0) * c2;
            const double i0 = 1.0 / g(0, 0), i1 = 1.0 / m01, i2 = 1.0 / det;
            sl << 0.0, 0.0, 0.0,  //
                g(1, 0) * i0, 0.0, 0.0,  //
                g(2, 0) * i0, (g(0, 0) * g(2, 1) - g(2, 0) * g(1, 0)) * i1, 0.0;
            inv_d << i0, g(0, 0) * i1, m01 * i2;
        }
    }

    // Both recursions from the terminal stage down; h arrives as h_N, gp/gv leave as
    // H_1 w_0 + h_1, and the stage factors and H_1 are kept.
    void recursion(const RhcStages& st, Vec& hp, Vec& hv, Vec& gp, Vec& gv) {
        if constexpr (Q == 3)
            recursion_unique(st, hp, hv, gp, gv);
        else
            recursion_blocks(st, hp, hv, gp, gv);
    }

    // Three axes: 3 x 3 blocks do not fill SIMD registers, so the arithmetic is scalar and
    // its amount is what counts. H is kept as its 21 distinct entries (the upper triangles of
    // Hpp and Hvv, all of Hpv; Hvp(i, j) = Hpv(j, i)), and only those are computed: about
    // half the operations of the full blocks.
    void recursion_unique(const RhcStages& st, Vec& hp, Vec& hv, Vec& gp, Vec& gv) {
        static_assert(Q == 3);
        const int N = m_.horizon;
        const double qw = m_.q_weight;
        constexpr int kUpper[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};  // (i, j) -> upper-triangle slot
        double pp[6], vv[6], pv[9];
        auto terminal_t = load(st.tangent + N * Q);
        for (int i = 0; i < 3; ++i)
            for (int j = i; j < 3; ++j) {
                pp[kUpper[i][j]] = m_.s_weight * ((i == j ? 1.0 : 0.0) - terminal_t[i] * terminal_t[j]);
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
            // H B, then Y = H B L^-T by columns.
            for (int r = 0; r < 3; ++r)
                for (int c = 0; c < 3; ++c) {
                    f.hb_p(r, c) = pp[kUpper[r < c ? r : c][r < c ? c : r]] * bp_[c] + pv[r * 3 + c] * bv_[c];
                    f.hb_v(r, c) = pv[c * 3 + r] * bp_[c] + vv[kUpper[r < c ? r : c][r < c ? c : r]] * bv_[c];
                }
            f.y_p = f.hb_p;
            f.y_v = f.hb_v;
            right_solve(f.sl, f.y_p);
            right_solve(f.sl, f.y_v);
            stages_[static_cast<std::size_t>(i)] = f;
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
            // H_i = A^T P A + Q M_i on the distinct entries.
            const Vec t = load(st.tangent + i * Q);
            double npp[6], nvv[6], npv[9];
            for (int r = 0; r < 3; ++r) {
                for (int c = r; c < 3; ++c) {
                    const int u = kUpper[r][c];
                    const double a = pp[u], b = vv[u], x = pv[r * 3 + c], y = pv[c * 3 + r];
                    npp[u] = ((tpp_[0](r, c) * a + tpp_[3](r, c) * b) + (tpp_[1](r, c) * x + tpp_[2](r, c) * y)) +
                             qw * ((r == c ? 1.0 : 0.0) - t[r] * t[c]);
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
        const double qw = m_.q_weight;
        // Terminal H_N = S M_N on the positions.
        // Hvp is carried along with Hpv (each the other's exact transpose) rather than
        // transposed: an Eigen expression with a transpose in it is evaluated scalar by scalar.
        Blk hpp = m_.s_weight * projector(st.tangent, N), hpv = Blk::Zero(), hvp = Blk::Zero(), hvv = Blk::Zero();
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
            f.y_p = f.hb_p;
            f.y_v = f.hb_v;
            right_solve(f.sl, f.y_p);
            right_solve(f.sl, f.y_v);
            stages_[static_cast<std::size_t>(i)] = f;
            if (i == 0) {
                h1_pp_ = hpp;
                h1_pv_ = hpv;
                h1_vp_ = hvp;
                h1_vv_ = hvv;
                g_start(f, st, 0, hp, hv, gp, gv);
                break;
            }
            h_step(f, st, i, hp, hv);
            // P = H - Y D^-1 Y^T, then H_i = A^T P A + Q M_i.
            downdate(f.y_p, f.y_v, f.inv_d, hpp, hpv, hvp, hvv);
            const Blk tpp = congruence(tpp_) + qw * projector(st.tangent, i);
            const Blk tpv = congruence(tpv_), tvp = congruence(tvp_), tvv = congruence(tvv_);
            hpp = tpp;
            hpv = tpv;
            hvp = tvp;
            hvv = tvv;
        }
    }

    // H -= Y D^-1 Y^T over the blocks, one exactly symmetric rank-1 term per input.
    EIGEN_ALWAYS_INLINE static void downdate(const Blk& yp, const Blk& yv, const Vec& inv_d, Blk& hpp, Blk& hpv, Blk& hvp, Blk& hvv) {
        for (int k = 0; k < Q; ++k) {
            const auto zpk = yp.col(k).matrix(), zvk = yv.col(k).matrix();
            hpp -= inv_d[k] * (zpk * zpk.transpose()).array();
            hpv -= inv_d[k] * (zpk * zvk.transpose()).array();
            hvp -= inv_d[k] * (zvk * zpk.transpose()).array();
            hvv -= inv_d[k] * (zvk * zvk.transpose()).array();
        }
    }

    // I - t_i t_i^T, exactly symmetric.
    EIGEN_ALWAYS_INLINE Blk projector(const double* tangents, int i) const {
        const Vec t = load(tangents + i * Q);
        return eye_ - (t.matrix() * t.matrix().transpose()).array();
    }

    RhcModel m_;
    Vec a11_, a12_, a21_, a22_, bp_, bv_, kp_, r_;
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
