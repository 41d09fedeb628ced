#pragma once
/// @file rhc_straightforward.hpp
/// The yardstick of the RHC step benchmark: the backward Riccati recursion of
/// docs/design.md section 5.3 written the obvious way with fixed-size Eigen types, dense A, B
/// and stacked outputs C(i) = [-M S_p; -T S_p] (contour and lag error) and full matrix
/// products, no structure exploited beyond the compile-time sizes. It is what a competent first
/// implementation looks like; the production RhcController must beat it.
///
/// `reference` estimator (held tangents are not modelled: the benchmark's tangents never
/// vanish), the base loop with or without feedforward, no integral action.

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <contourlab/contourlab.hpp>

namespace contourlab_bench {

/// The straightforward recursion for Q axes (state x = [p_1 v_1 ... p_Q v_Q]).
template <int Q>
class StraightforwardRhc {
public:
    static constexpr int N = 2 * Q;
    using MatN = Eigen::Matrix<double, N, N>;
    using MatNQ = Eigen::Matrix<double, N, Q>;
    using MatQN = Eigen::Matrix<double, Q, N>;
    using MatQ = Eigen::Matrix<double, Q, Q>;
    using VecN = Eigen::Matrix<double, N, 1>;
    using VecQ = Eigen::Matrix<double, Q, 1>;

    /// @param settings  horizon, weights and base loop (estimator and integral are ignored)
    /// @param machine   Q axes; its design models and P gains define A, B and Kp
    StraightforwardRhc(const contourlab::RhcSettings& settings, const contourlab::MachineModel& machine)
        : horizon_(settings.horizon), q_weight_(settings.q), s_weight_(settings.s), lag_weight_(settings.lag) {
        a_.setZero();
        b_.setZero();
        r_ = MatQ::Identity() * settings.r;
        for (int a = 0; a < Q; ++a) {
            const auto& axis = machine.axes[static_cast<std::size_t>(a)];
            const contourlab::DiscreteAxisModel d = contourlab::discretise(axis.design, machine.ts);
            kp_[a] = axis.kp;
            ff_[a] = settings.feedforward ? 1.0 / (machine.ts * axis.design.kv) : 0.0;
            a_(2 * a, 2 * a) = 1.0 - d.bp * axis.kp;
            a_(2 * a, 2 * a + 1) = d.pv;
            a_(2 * a + 1, 2 * a) = -d.bv * axis.kp;
            a_(2 * a + 1, 2 * a + 1) = d.a;
            b_(2 * a, a) = d.bp;
            b_(2 * a + 1, a) = d.bv;
        }
    }

    /// u(k) for the window in ctx (reference rows R(k..k+N), tangents t(k..k+N)), V.
    void compute(const contourlab::ControlContext& ctx, VecQ& u) {
        MatN h = MatN::Zero();
        VecN hv = VecN::Zero();
        MatQN c, cl;
        VecQ d, dl;
        output(ctx, horizon_, c, d, cl, dl);
        h = s_weight_ * c.transpose() * c + lag_weight_ * cl.transpose() * cl;
        hv = s_weight_ * c.transpose() * d + lag_weight_ * cl.transpose() * dl;
        Eigen::LLT<MatQ> llt;
        VecN g;
        for (int i = horizon_ - 1; i >= 0; --i) {
            VecN w;
            VecQ kr;
            for (int a = 0; a < Q; ++a)
                kr[a] = kp_[a] * ctx.reference[i * Q + a] +
                        ff_[a] * (ctx.reference[(i + 1) * Q + a] - ctx.reference[i * Q + a]);
            w = b_ * kr;
            const MatNQ hb = h * b_;
            const MatQ gram = r_ + b_.transpose() * hb;
            llt.compute(gram);
            g = h * w + hv;
            if (i == 0) break;
            const MatQN k = llt.solve(hb.transpose());
            const MatN p = h - hb * k;
            const VecN gv = g - hb * llt.solve(b_.transpose() * g);
            output(ctx, i, c, d, cl, dl);
            hv = a_.transpose() * gv + q_weight_ * c.transpose() * d + lag_weight_ * cl.transpose() * dl;
            const MatN hn = a_.transpose() * p * a_ + q_weight_ * c.transpose() * c + lag_weight_ * cl.transpose() * cl;
            h = 0.5 * (hn + hn.transpose());
        }
        VecN x0;
        for (int a = 0; a < Q; ++a) {
            x0[2 * a] = (*ctx.position)[a];
            x0[2 * a + 1] = (*ctx.velocity)[a];
        }
        g += h * (a_ * x0);
        u = -llt.solve(b_.transpose() * g);
        for (int a = 0; a < Q; ++a) u[a] += ff_[a] * (ctx.reference[Q + a] - ctx.reference[a]);
    }

private:
    // eps(i) = C x + d with C = -M S_p, d = M R(i), M = I - t t^T; the lag error
    // l(i) = Cl x + dl with Cl = -T S_p, dl = T R(i), T = t t^T.
    void output(const contourlab::ControlContext& ctx, int i, MatQN& c, VecQ& d, MatQN& cl, VecQ& dl) const {
        VecQ t = Eigen::Map<const VecQ>(ctx.tangent + i * Q);
        const double norm = t.norm();
        t = norm > 1e-12 ? VecQ(t / norm) : VecQ(VecQ::Zero());
        const MatQ m = MatQ::Identity() - t * t.transpose(), tt = t * t.transpose();
        c.setZero();
        cl.setZero();
        for (int a = 0; a < Q; ++a) {
            c.col(2 * a) = -m.col(a);
            cl.col(2 * a) = -tt.col(a);
        }
        d = m * Eigen::Map<const VecQ>(ctx.reference + i * Q);
        dl = tt * Eigen::Map<const VecQ>(ctx.reference + i * Q);
    }

    int horizon_;
    double q_weight_, s_weight_, lag_weight_;
    MatN a_;
    MatNQ b_;
    MatQ r_;
    VecQ kp_, ff_;
};

}  // namespace contourlab_bench
