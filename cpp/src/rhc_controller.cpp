#include "contourlab/rhc_controller.hpp"

#include <cmath>
#include <string>
#include <utility>

#include "contourlab/axis_model.hpp"
#include "contourlab/error.hpp"

namespace contourlab {

namespace {
// Longest horizon accepted: beyond it the per-step cost (linear in N) stops being a control
// law anyone would run at 1 kHz, and a typo like 20000 should not silently take minutes.
constexpr int kMaxHorizon = 10000;

bool finite_nonnegative(double v) { return std::isfinite(v) && v >= 0; }
}  // namespace

void RhcSettings::validate() const {
    if (horizon < 1 || horizon > kMaxHorizon)
        throw Error("rhc: horizon must be 1 to " + std::to_string(kMaxHorizon) + " control steps, got " +
                    std::to_string(horizon));
    if (!finite_nonnegative(q)) throw Error("rhc: weight q must be a finite number >= 0, 1/mm^2");
    if (!finite_nonnegative(s)) throw Error("rhc: weight s must be a finite number >= 0, 1/mm^2");
    if (!(r > 0) || !std::isfinite(r)) throw Error("rhc: weight r must be a positive finite number, 1/V^2");
    for (int i = 0; i < r_axis.size(); ++i)
        if (!(r_axis[i] > 0) || !std::isfinite(r_axis[i]))
            throw Error("rhc: per-axis weight r must be positive and finite on every axis, 1/V^2");
    if (!finite_nonnegative(integral)) throw Error("rhc: integral weight must be a finite number >= 0, 1/(mm^2 s^2)");
    // z(k+1) = z(k) + Ts eps(k) does not depend on u(k): with N = 1 the integrator would
    // be weighted but never acted on.
    if (integral > 0 && horizon < 2) throw Error("rhc: integral action needs a horizon of at least 2 control steps");
}

RhcController::RhcController(RhcSettings settings) : settings_(std::move(settings)) {
    settings_.validate();
    const auto stages = static_cast<std::size_t>(settings_.horizon) + 1;
    rc_.resize(stages);
    t_.resize(stages);
}

void RhcController::reset(const MachineModel& machine) {
    machine.validate();
    q_ = machine.axis_count();
    if (settings_.r_axis.size() != 0 && settings_.r_axis.size() != q_)
        throw Error("rhc: per-axis r has " + std::to_string(settings_.r_axis.size()) + " entries, the machine has " +
                    std::to_string(q_) + " axes");
    nx_ = 2 * q_;
    n_ = nx_ + (settings_.integral > 0 ? q_ : 0);
    ts_ = machine.ts;

    coords_.resize(q_);
    kp_.resize(q_);
    r_diag_.resize(q_);
    a_bar_.setZero(nx_, nx_);
    b_.setZero(n_, q_);
    for (int a = 0; a < q_; ++a) {
        const AxisConfig& axis = machine.axes[static_cast<std::size_t>(a)];
        const DiscreteAxisModel d = discretise(axis.design, machine.ts);
        coords_[a] = axis.path_coordinate;
        kp_[a] = axis.kp;
        r_diag_[a] = settings_.r_axis.size() ? settings_.r_axis[a] : settings_.r;
        const int p = 2 * a, v = p + 1;
        // Closing the P loop, Vc = Kp (R - p) + u, subtracts B Kp from the position column.
        a_bar_(p, p) = 1.0 - d.bp * axis.kp;
        a_bar_(p, v) = d.pv;
        a_bar_(v, p) = -d.bv * axis.kp;
        a_bar_(v, v) = d.a;
        b_(p, a) = d.bp;
        b_(v, a) = d.bv;
    }
    for (std::size_t i = 0; i < rc_.size(); ++i) {
        rc_[i].setZero(q_);
        t_[i].setZero(q_);
    }
    z_.setZero(q_);
    eps_now_.setZero(q_);

    a_i_.setZero(n_, n_);
    h_.setZero(n_, n_);
    h_next_.setZero(n_, n_);
    ph_.setZero(n_, n_);
    cqc_.setZero(n_, n_);
    hv_.setZero(n_);
    hv_next_.setZero(n_);
    w_i_.setZero(n_);
    x0_.setZero(n_);
    g_.setZero(n_);
    cqd_.setZero(n_);
    hb_.setZero(n_, q_);
    c_i_.setZero(q_, n_);
    kgain_.setZero(q_, n_);
    m_i_.setZero(q_, q_);
    gram_.setZero(q_, q_);
    d_i_.setZero(q_);
    tmp_q_.setZero(q_);
    llt_.compute(AxisMatrix::Identity(q_, q_));  // sizes its storage once
}

void RhcController::stage_points(const ControlContext& ctx) {
    const int stages = settings_.horizon + 1;
    const bool foot = settings_.estimator == ContourEstimator::foot && ctx.path && ctx.foot && ctx.segment && ctx.arc &&
                      ctx.path->size() > 0;
    if (!foot) {
        for (int i = 0; i < stages; ++i) {
            rc_[static_cast<std::size_t>(i)] = Eigen::Map<const AxisVector>(ctx.reference + i * q_, q_);
            t_[static_cast<std::size_t>(i)] = Eigen::Map<const AxisVector>(ctx.tangent + i * q_, q_);
            normalise_tangent(t_[static_cast<std::size_t>(i)]);
        }
        return;
    }
    const Path& path = *ctx.path;
    path_point_in_axes(path, ctx.foot->segment, ctx.foot->s, coords_, ctx.reference, rc_[0], t_[0]);
    carrier_.start(path, ctx.segment[0], ctx.arc[0], ctx.foot->segment, ctx.foot->s);
    for (int i = 1; i < stages; ++i) {
        int seg = 0;
        double s = 0;
        carrier_.locate(path, ctx.segment[i], ctx.arc[i], seg, s);
        path_point_in_axes(path, seg, s, coords_, ctx.reference + i * q_, rc_[static_cast<std::size_t>(i)],
                           t_[static_cast<std::size_t>(i)]);
    }
}

void RhcController::stage_output(int i) {
    const AxisVector& t = t_[static_cast<std::size_t>(i)];
    m_i_.setIdentity(q_, q_);
    m_i_.noalias() -= t * t.transpose();
    // C = -M S_p: S_p picks the positions, the even states.
    c_i_.setZero(q_, n_);
    for (int a = 0; a < q_; ++a) c_i_.col(2 * a) = -m_i_.col(a);
    d_i_.noalias() = m_i_ * rc_[static_cast<std::size_t>(i)];
}

void RhcController::stage_dynamics(const double* reference_row) {
    // Plant rows: Abar and w = B Kp R(i); integrator rows: z+ = z + Ts (C x + d).
    a_i_.setZero(n_, n_);
    a_i_.topLeftCorner(nx_, nx_) = a_bar_;
    for (int a = 0; a < q_; ++a) tmp_q_[a] = kp_[a] * reference_row[a];
    w_i_.noalias() = b_ * tmp_q_;
    if (n_ > nx_) {
        a_i_.block(nx_, 0, q_, nx_) = ts_ * c_i_.leftCols(nx_);
        a_i_.block(nx_, nx_, q_, q_).setIdentity();
        w_i_.tail(q_) = ts_ * d_i_;
    }
}

void RhcController::compute(const ControlContext& ctx, AxisVector& u) {
    const int N = settings_.horizon;
    const bool integral = n_ > nx_;
    stage_points(ctx);

    // The estimate at step k: for the integrator, and for whoever inspects the controller.
    const AxisVector& position = *ctx.position;
    contour_estimate(rc_[0], position, t_[0], eps_now_);
    if (integral) {
        // Keep z in the current normal space: its tangential part cannot be changed by any
        // contour error and, as the tangent turns, would leak into the normal direction as bias.
        z_ -= t_[0] * t_[0].dot(z_);
    }

    // Stage cost weight*(eps^T eps) (+ W z^T z) as H += C~^T Q~ C~, h += C~^T Q~ d~.
    auto add_cost = [&](double weight, RhcMatrix& H, RhcVector& h) {
        cqc_.noalias() = c_i_.transpose() * c_i_;
        H += weight * cqc_;
        cqd_.noalias() = c_i_.transpose() * d_i_;
        h += weight * cqd_;
        if (integral) H.block(nx_, nx_, q_, q_).diagonal().array() += settings_.integral;
    };

    // Terminal value V_N.
    stage_output(N);
    h_.setZero(n_, n_);
    hv_.setZero(n_);
    add_cost(settings_.s, h_, hv_);

    // Backward to V_1; stage 0 only yields u(k).
    for (int i = N - 1; i >= 0; --i) {
        stage_output(i);
        stage_dynamics(ctx.reference + i * q_);
        hb_.noalias() = h_ * b_;                       // H B
        gram_.noalias() = b_.transpose() * hb_;        // G = R + B^T H B
        gram_.diagonal() += r_diag_;
        llt_.compute(gram_);
        g_.noalias() = h_ * w_i_;                      // H w + h
        g_ += hv_;
        if (i == 0) break;
        kgain_ = hb_.transpose();
        llt_.solveInPlace(kgain_);                     // G^-1 B^T H
        ph_ = h_;
        ph_.noalias() -= hb_ * kgain_;                 // H - H B G^-1 B^T H
        tmp_q_.noalias() = b_.transpose() * g_;
        llt_.solveInPlace(tmp_q_);
        g_.noalias() -= hb_ * tmp_q_;                  // (I - H B G^-1 B^T)(H w + h)
        hv_next_.noalias() = a_i_.transpose() * g_;
        cqc_.noalias() = ph_ * a_i_;
        h_next_.noalias() = a_i_.transpose() * cqc_;
        add_cost(settings_.q, h_next_, hv_next_);
        // Rounding makes H drift from symmetric over long horizons; the true H is symmetric.
        h_ = 0.5 * (h_next_ + h_next_.transpose());
        hv_ = hv_next_;
    }

    // u(k) = -(R + B^T H B)^-1 B^T (H (Abar x + w) + h), with gram_, g_ = H w_0 + h at stage 0.
    x0_.setZero(n_);
    for (int a = 0; a < q_; ++a) {
        x0_[2 * a] = position[a];
        x0_[2 * a + 1] = (*ctx.velocity)[a];
    }
    if (integral) x0_.tail(q_) = z_;
    w_i_.noalias() = a_i_ * x0_;
    g_.noalias() += h_ * w_i_;
    tmp_q_.noalias() = b_.transpose() * g_;
    llt_.solveInPlace(tmp_q_);
    u = -tmp_q_;

    if (integral) z_ += ts_ * eps_now_;
}

}  // namespace contourlab
