#include "contourlab/rhc_controller.hpp"

#include <cmath>
#include <memory>
#include <string>
#include <utility>

#include "contourlab/axis_model.hpp"
#include "contourlab/error.hpp"
#include "rhc_kernel.hpp"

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

RhcController::RhcController(RhcSettings settings) : settings_(std::move(settings)) { settings_.validate(); }

RhcController::~RhcController() = default;

namespace {

// The kernel for q axes: the block kernel for 1 to 3 axes without integral action (the
// default), the general one with fixed sizes for 2 and 3 axes with it, sized at run time
// otherwise.
template <bool Integral>
std::unique_ptr<detail::RhcKernelBase> make_kernel(const detail::RhcModel& model) {
    if constexpr (!Integral) {
        if (model.q == 1) return std::make_unique<detail::RhcBlockKernel<1>>(model);
        if (model.q == 2) return std::make_unique<detail::RhcBlockKernel<2>>(model);
        if (model.q == 3) return std::make_unique<detail::RhcBlockKernel<3>>(model);
    }
    switch (model.q) {
    case 2: return std::make_unique<detail::RhcKernel<2, Integral>>(model);
    case 3: return std::make_unique<detail::RhcKernel<3, Integral>>(model);
    default: return std::make_unique<detail::RhcKernel<Eigen::Dynamic, Integral>>(model);
    }
}

// The model of the axes in mask (bit a: axis a), in axis order.
detail::RhcModel sub_model(const detail::RhcModel& full, unsigned mask) {
    detail::RhcModel m = full;
    int q = 0;
    for (int a = 0; a < full.q; ++a) q += (mask >> a) & 1u;
    m.q = q;
    for (auto [dst, src] : {std::pair{&m.a11, &full.a11}, {&m.a12, &full.a12}, {&m.a21, &full.a21},
                            {&m.a22, &full.a22}, {&m.bp, &full.bp}, {&m.bv, &full.bv}, {&m.kp, &full.kp},
                            {&m.r, &full.r}}) {
        dst->resize(q);
        for (int a = 0, j = 0; a < full.q; ++a)
            if ((mask >> a) & 1u) (*dst)[j++] = (*src)[a];
    }
    return m;
}

}  // namespace

void RhcController::reset(const MachineModel& machine) {
    machine.validate();
    q_ = machine.axis_count();
    if (settings_.r_axis.size() != 0 && settings_.r_axis.size() != q_)
        throw Error("rhc: per-axis r has " + std::to_string(settings_.r_axis.size()) + " entries, the machine has " +
                    std::to_string(q_) + " axes");
    const bool integral = settings_.integral > 0;
    nx_ = 2 * q_;
    n_ = nx_ + (integral ? q_ : 0);
    ts_ = machine.ts;

    detail::RhcModel model;
    model.q = q_;
    model.horizon = settings_.horizon;
    model.ts = ts_;
    model.q_weight = settings_.q;
    model.s_weight = settings_.s;
    model.w_weight = settings_.integral;
    for (AxisVector* v : {&model.a11, &model.a12, &model.a21, &model.a22, &model.bp, &model.bv, &model.kp, &model.r})
        v->setZero(q_);
    coords_.resize(q_);
    kp_.resize(q_);
    a_bar_.setZero(nx_, nx_);
    b_.setZero(n_, q_);
    for (int a = 0; a < q_; ++a) {
        const AxisConfig& axis = machine.axes[static_cast<std::size_t>(a)];
        const DiscreteAxisModel d = discretise(axis.design, machine.ts);
        coords_[a] = axis.path_coordinate;
        kp_[a] = axis.kp;
        const int p = 2 * a, v = p + 1;
        // Closing the P loop, Vc = Kp (R - p) + u, subtracts B Kp from the position column.
        a_bar_(p, p) = 1.0 - d.bp * axis.kp;
        a_bar_(p, v) = d.pv;
        a_bar_(v, p) = -d.bv * axis.kp;
        a_bar_(v, v) = d.a;
        b_(p, a) = d.bp;
        b_(v, a) = d.bv;
        model.a11[a] = a_bar_(p, p);
        model.a12[a] = a_bar_(p, v);
        model.a21[a] = a_bar_(v, p);
        model.a22[a] = a_bar_(v, v);
        model.bp[a] = d.bp;
        model.bv[a] = d.bv;
        model.kp[a] = axis.kp;
        model.r[a] = settings_.r_axis.size() ? settings_.r_axis[a] : settings_.r;
    }
    const auto entries = static_cast<std::size_t>(settings_.horizon + 1) * static_cast<std::size_t>(q_);
    rc_.assign(entries, 0.0);
    t_.assign(entries, 0.0);
    sub_reference_.assign(entries, 0.0);
    sub_tangent_.assign(entries, 0.0);
    sub_point_.assign(entries, 0.0);
    for (AxisVector* v : {&sub_p_, &sub_v_, &sub_z_, &sub_u_}) v->setZero(q_);
    z_.setZero(q_);
    eps_now_.setZero(q_);
    point_.setZero(q_);
    tangent_.setZero(q_);
    // One kernel per group of axes that may be solved on its own (see compute()); beyond
    // three axes only the whole machine's.
    full_mask_ = (1u << q_) - 1u;
    kernels_.clear();
    kernels_.resize(full_mask_ + 1u);
    for (unsigned mask = q_ <= kMaxSplitAxes ? 1u : full_mask_; mask <= full_mask_; ++mask) {
        const detail::RhcModel m = sub_model(model, mask);
        kernels_[mask] = integral ? make_kernel<true>(m) : make_kernel<false>(m);
    }
}

const double* RhcController::stage_points(const ControlContext& ctx) {
    const int stages = settings_.horizon + 1;
    const bool foot = settings_.estimator == ContourEstimator::foot && ctx.path && ctx.foot && ctx.segment && ctx.arc &&
                      ctx.path->size() > 0;
    auto store = [&](int i) {
        for (int a = 0; a < q_; ++a) {
            rc_[static_cast<std::size_t>(i * q_ + a)] = point_[a];
            t_[static_cast<std::size_t>(i * q_ + a)] = tangent_[a];
        }
    };
    if (!foot) {
        // Rc(i) = R(i): the reference rows serve as they are.
        for (int i = 0; i < stages; ++i) {
            tangent_ = Eigen::Map<const AxisVector>(ctx.tangent + i * q_, q_);
            normalise_tangent(tangent_);
            for (int a = 0; a < q_; ++a) t_[static_cast<std::size_t>(i * q_ + a)] = tangent_[a];
        }
        return ctx.reference;
    }
    const Path& path = *ctx.path;
    path_point_in_axes(path, ctx.foot->segment, ctx.foot->s, coords_, ctx.reference, point_, tangent_);
    store(0);
    carrier_.start(path, ctx.segment[0], ctx.arc[0], ctx.foot->segment, ctx.foot->s);
    carrier_.carry(path, ctx.segment + 1, ctx.arc + 1, stages - 1, coords_, ctx.reference + q_, rc_.data() + q_,
                   t_.data() + q_);
    return rc_.data();
}

void RhcController::compute(const ControlContext& ctx, AxisVector& u) {
    const bool integral = n_ > nx_;
    detail::RhcStages stages;
    stages.reference = ctx.reference;
    stages.point = stage_points(ctx);
    stages.tangent = t_.data();

    // The estimate at step k: for the integrator, and for whoever inspects the controller.
    const AxisVector& position = *ctx.position;
    point_ = Eigen::Map<const AxisVector>(stages.point, q_);
    tangent_ = Eigen::Map<const AxisVector>(stages.tangent, q_);
    contour_estimate(point_, position, tangent_, eps_now_);
    if (integral) {
        // Keep z in the current normal space: its tangential part cannot be changed by any
        // contour error and, as the tangent turns, would leak into the normal direction as bias.
        z_ -= tangent_ * tangent_.dot(z_);
    }
    // An axis whose tangent component is zero at every stage stands over the whole window.
    // M = I - t t^T is then block diagonal between the moving and the standing axes, and so
    // is every matrix of the problem (A, B, R, C^T Q C): the two groups are independent
    // problems. The standing group's tangents are all zero, so its kernel reuses its
    // factors; a planar contour on a three-axis mill costs a two-axis step.
    unsigned moving = 0;
    if (q_ <= kMaxSplitAxes) {
        const double* t = stages.tangent;
        for (int i = 0; i <= settings_.horizon; ++i, t += q_)
            for (int a = 0; a < q_; ++a)
                if (t[a] != 0.0) moving |= 1u << a;
    }
    if (q_ > kMaxSplitAxes || moving == full_mask_ || moving == 0) {
        kernels_[full_mask_]->solve(stages, position, *ctx.velocity, z_, u);
    } else {
        solve_group(moving, stages, ctx, u);
        solve_group(full_mask_ & ~moving, stages, ctx, u);
    }
    if (integral) z_ += ts_ * eps_now_;
}

void RhcController::solve_group(unsigned mask, const detail::RhcStages& stages, const ControlContext& ctx,
                                AxisVector& u) {
    int axes[kMaxAxes];
    int m = 0;
    for (int a = 0; a < q_; ++a)
        if ((mask >> a) & 1u) axes[m++] = a;
    const int rows = settings_.horizon + 1;
    for (int i = 0; i < rows; ++i)
        for (int j = 0; j < m; ++j) {
            const std::size_t from = static_cast<std::size_t>(i * q_ + axes[j]);
            const std::size_t to = static_cast<std::size_t>(i * m + j);
            sub_reference_[to] = stages.reference[from];
            sub_tangent_[to] = stages.tangent[from];
            sub_point_[to] = stages.point[from];
        }
    sub_p_.resize(m);
    sub_v_.resize(m);
    sub_z_.resize(m);
    sub_u_.resize(m);
    for (int j = 0; j < m; ++j) {
        sub_p_[j] = (*ctx.position)[axes[j]];
        sub_v_[j] = (*ctx.velocity)[axes[j]];
        sub_z_[j] = z_[axes[j]];
    }
    detail::RhcStages sub;
    sub.reference = sub_reference_.data();
    sub.tangent = sub_tangent_.data();
    sub.point = sub_point_.data();
    kernels_[mask]->solve(sub, sub_p_, sub_v_, sub_z_, sub_u_);
    for (int j = 0; j < m; ++j) u[axes[j]] = sub_u_[j];
}

}  // namespace contourlab
