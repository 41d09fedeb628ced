#pragma once
/// @file cross_coupled_controller.hpp
/// Koren's cross-coupled controller (`ccc`), generalised to q axes: a PI compensator on the
/// estimated contour-error vector eps = (I - t t^T)(R - P) (t: unit commanded velocity, the
/// last one while the reference stands), added to every axis's command:
/// u = Kc eps + Ki sum(eps Ts).

#include <string>

#include "contourlab/controller.hpp"

namespace contourlab {

/// Gains of the cross-coupled compensator.
struct CrossCoupledSettings {
    /// Proportional gain on the contour error, V/mm. The default raises the loop gain normal
    /// to the path from Kp kv = 37.5 1/s to 9x that on the paper's drives while staying well
    /// inside the sampled loop's stability margin (Kc kv Ts = 0.3 on the paper's drives).
    double kc = 4.0;
    /// Integral gain, V/(mm s): a zero at Ki/Kc = 25 rad/s, below the loop's crossover.
    double ki = 100.0;

    /// Throws Error naming the bad field.
    void validate() const;
};

class CrossCoupledController final : public Controller {
public:
    /// @throws Error on negative or non-finite gains
    explicit CrossCoupledController(CrossCoupledSettings settings = {});

    std::string name() const override { return "ccc"; }
    void reset(const MachineModel& machine) override;
    void compute(const ControlContext& context, AxisVector& u) override;

    const CrossCoupledSettings& settings() const { return settings_; }
    /// The integrated contour error sum(eps Ts), mm s.
    const AxisVector& integrator() const { return integral_; }

private:
    CrossCoupledSettings settings_;
    double ts_ = 1e-3;
    AxisVector integral_, eps_, target_, t_, tangent_in_;  // t_: last unit tangent (zero before any)
};

}  // namespace contourlab
