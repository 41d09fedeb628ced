#include "contourlab/cross_coupled_controller.hpp"

#include <cmath>

#include "contourlab/contour_estimator.hpp"
#include "contourlab/error.hpp"

namespace contourlab {

void CrossCoupledSettings::validate() const {
    if (!(kc >= 0) || !std::isfinite(kc)) throw Error("ccc: gain kc must be a finite number >= 0, V/mm");
    if (!(ki >= 0) || !std::isfinite(ki)) throw Error("ccc: gain ki must be a finite number >= 0, V/(mm s)");
}

CrossCoupledController::CrossCoupledController(CrossCoupledSettings settings) : settings_(settings) {
    settings_.validate();
}

void CrossCoupledController::reset(const MachineModel& machine) {
    machine.validate();
    const int q = machine.axis_count();
    ts_ = machine.ts;
    integral_.setZero(q);
    eps_.setZero(q);
    target_.setZero(q);
    t_.setZero(q);
    tangent_in_.setZero(q);
}

void CrossCoupledController::compute(const ControlContext& ctx, AxisVector& u) {
    const int q = static_cast<int>(integral_.size());
    target_ = Eigen::Map<const AxisVector>(ctx.reference, q);
    // Where the reference stands (dwells, the end of a move) the commanded velocity has no
    // direction: keep the last one, as Koren's controller keeps the current block's. With
    // M = I there, the whole following error (13 mm at 30 m/min) would count as contour
    // error and kick the axes at every stop.
    tangent_in_ = Eigen::Map<const AxisVector>(ctx.tangent, q);
    normalise_tangent(tangent_in_);
    if (tangent_in_.squaredNorm() > 0) t_ = tangent_in_;
    contour_estimate(target_, *ctx.position, t_, eps_);
    // Integrate in the path's moving frame: the part of the sum along the new tangent is
    // dropped, or a turning path would rotate old normal error into a tangential push.
    integral_ -= t_ * t_.dot(integral_);
    integral_ += ts_ * eps_;
    u = settings_.kc * eps_ + settings_.ki * integral_;
}

}  // namespace contourlab
