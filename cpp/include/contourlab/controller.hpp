#pragma once
/// @file controller.hpp
/// The contouring-controller interface: each control period it returns the additive
/// correction u (V per axis) to the P position loop's command, Vc = Kp (R - p) + u.

#include <string>

#include "contourlab/machine.hpp"
#include "contourlab/path.hpp"
#include "contourlab/types.hpp"

namespace contourlab {

/// What a controller sees at control step k. Arrays are row-major with one row per control
/// step and one column per axis, starting at step k; `rows` rows are valid (at least
/// horizon() + 1; past the program's end the reference holds its last value).
struct ControlContext {
    long k = 0;                    ///< control step index
    double time_s = 0;             ///< k * Ts, s
    const AxisVector* position = nullptr;  ///< measured positions, mm
    const AxisVector* velocity = nullptr;  ///< measured velocities, mm/s
    const double* reference = nullptr;     ///< R(k..), mm
    const double* tangent = nullptr;       ///< unit path tangent at R(k..) (zero when standing)
    const int* segment = nullptr;          ///< path segment of R(k..)
    const double* arc = nullptr;           ///< arc length of R(k..) within its segment, mm
    long rows = 0;
    const FootPoint* foot = nullptr;  ///< nearest path point to the measured position (if the controller needs_foot())
    const Path* path = nullptr;       ///< the programmed path, or null when running without geometry
};

/// A contouring controller. reset() allocates; compute() must not.
class Controller {
public:
    virtual ~Controller() = default;
    /// Short name as the CLI spells it: "p", "pff", "ccc", "rhc".
    virtual std::string name() const = 0;
    /// Future reference rows compute() reads beyond the current one.
    virtual int horizon() const { return 0; }
    /// Whether compute() reads ControlContext::foot.
    virtual bool needs_foot() const { return false; }
    /// Prepare for a run on this machine (sizes, discretised models); called before step 0.
    virtual void reset(const MachineModel& machine) = 0;
    /// The correction u (V, one entry per axis; u arrives sized and zeroed).
    virtual void compute(const ControlContext& context, AxisVector& u) = 0;
};

/// Independent-axis P control: no correction (the paper's baseline).
class PController final : public Controller {
public:
    std::string name() const override { return "p"; }
    void reset(const MachineModel&) override {}
    void compute(const ControlContext&, AxisVector& u) override { u.setZero(); }
};

}  // namespace contourlab
