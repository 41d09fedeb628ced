#pragma once
/// @file feedforward_controller.hpp
/// P control plus velocity feedforward (`pff`, what industry uses): u = v_ref / kv, with
/// v_ref = (R(k+1) - R(k)) / Ts from the reference window and kv the design model's gain.
/// With a plant whose steady-state gain equals kv it removes the ramp following error.

#include <string>

#include "contourlab/controller.hpp"

namespace contourlab {

class FeedforwardController final : public Controller {
public:
    std::string name() const override { return "pff"; }
    /// Reads R(k+1).
    int horizon() const override { return 1; }
    void reset(const MachineModel& machine) override;
    void compute(const ControlContext& context, AxisVector& u) override;

private:
    AxisVector gain_;  // 1 / (Ts kv) per axis, V/mm
};

}  // namespace contourlab
