#include "contourlab/feedforward_controller.hpp"

namespace contourlab {

void FeedforwardController::reset(const MachineModel& machine) {
    machine.validate();
    const int q = machine.axis_count();
    gain_.resize(q);
    for (int a = 0; a < q; ++a) gain_[a] = 1.0 / (machine.ts * machine.axes[static_cast<std::size_t>(a)].design.kv);
}

void FeedforwardController::compute(const ControlContext& ctx, AxisVector& u) {
    const int q = static_cast<int>(gain_.size());
    for (int a = 0; a < q; ++a) u[a] = gain_[a] * (ctx.reference[q + a] - ctx.reference[a]);
}

}  // namespace contourlab
