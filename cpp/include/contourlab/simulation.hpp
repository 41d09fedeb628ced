#pragma once
/// @file simulation.hpp
/// The fixed-rate loop: sample the sensors, run the controller, close the P position loops,
/// hold the command and integrate every axis's plant by RK4 sub-steps; measure the true
/// contour error against the exact path. Runs in chunks so long programs stream.

#include <memory>
#include <random>
#include <string>
#include <vector>

#include "contourlab/controller.hpp"
#include "contourlab/machine.hpp"
#include "contourlab/path.hpp"
#include "contourlab/plant.hpp"
#include "contourlab/types.hpp"

namespace contourlab {

/// How a run() call ended.
struct SimulationStatus {
    bool diverged = false;  ///< the state or the command left the sane bound
    long step = -1;         ///< step at which it diverged (global index), else -1
    double time_s = 0;      ///< its time, s
    std::string reason;     ///< what went wrong, for the user
    long steps_done = 0;    ///< steps completed by this call
};

/// Where run() writes one chunk's results; each pointer may be null to skip that output.
/// Matrices are row-major, one row per step and one column per axis.
struct SimulationOutput {
    double* position = nullptr;       ///< true axis positions after each step's measurement instant, mm (n x q)
    double* velocity = nullptr;       ///< true axis velocities, mm/s (n x q)
    double* command = nullptr;        ///< velocity commands Vc applied, V (n x q)
    double* contour_error = nullptr;  ///< distance from the true position to the path, mm (n)
};

/// One simulation of one machine under one controller along one path.
class Simulation {
public:
    /// @param machine     the machine (validated here)
    /// @param path        exact programmed path, or null (then no contour error is measured)
    /// @param controller  the contouring controller (null: P control)
    /// @param fill        path coordinates for the X/Y/Z the machine lacks, mm
    /// @throws Error on a bad machine or a controller that does not fit it
    Simulation(MachineModel machine, std::shared_ptr<const Path> path,
               std::shared_ptr<Controller> controller, const Vector3& fill = Vector3::Zero());

    /// Put every axis at rest at these positions (mm) and restart time at zero.
    void reset(const AxisVector& position, int first_segment = 0, double first_arc = 0);

    /// Run n control steps on the next chunk of samples. reference and tangent have at least
    /// n + horizon() rows and q columns; segment and arc as many entries.
    /// @throws Error on inconsistent sizes
    SimulationStatus run(const Eigen::Ref<const RowMatrix>& reference,
                         const Eigen::Ref<const RowMatrix>& tangent,
                         const Eigen::Ref<const Eigen::VectorXi>& segment,
                         const Eigen::Ref<const Eigen::VectorXd>& arc, long n,
                         const SimulationOutput& out);

    const MachineModel& machine() const { return machine_; }
    const Controller& controller() const { return *controller_; }
    int horizon() const { return controller_->horizon(); }
    long steps_done() const { return steps_; }
    /// Simulated time, s.
    double time() const { return static_cast<double>(steps_) * machine_.ts; }
    /// Current true axis positions, mm.
    const AxisVector& position() const { return position_; }

    /// Tracking error (mm) beyond which a run counts as diverged.
    double divergence_bound_mm = 1000.0;

private:
    Vector3 embed(const AxisVector& position) const;

    MachineModel machine_;
    std::shared_ptr<const Path> path_;
    std::shared_ptr<Controller> controller_;
    Vector3 fill_;
    int q_ = 0;
    int substeps_ = 1;
    double h_ = 0;
    long steps_ = 0;
    std::vector<AxisPlantState> states_;
    // Per axis: whole-period map of a disturbance-free plant (linear_[i]), else RK4 sub-steps.
    std::vector<PlantPeriodMap> period_;
    std::vector<unsigned char> linear_;
    // The measured foot point has followed the true one exactly so far (ideal sensors).
    bool feet_equal_ = true;
    AxisVector position_, velocity_, measured_position_, measured_velocity_, command_, u_;
    FootPoint true_foot_, measured_foot_;
    std::mt19937_64 rng_;
    std::normal_distribution<double> noise_{0.0, 1.0};
};

}  // namespace contourlab
