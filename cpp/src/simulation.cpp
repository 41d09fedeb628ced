#include "contourlab/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "contourlab/error.hpp"

namespace contourlab {

Simulation::Simulation(MachineModel machine, std::shared_ptr<const Path> path, std::shared_ptr<Controller> controller,
                       const Vector3& fill)
    : machine_(std::move(machine)), path_(std::move(path)), controller_(std::move(controller)), fill_(fill) {
    machine_.validate();
    if (!controller_) controller_ = std::make_shared<PController>();
    q_ = machine_.axis_count();
    substeps_ = machine_.substeps();
    h_ = machine_.ts / substeps_;
    states_.resize(static_cast<std::size_t>(q_));
    period_.resize(static_cast<std::size_t>(q_));
    linear_.resize(static_cast<std::size_t>(q_));
    for (int i = 0; i < q_; ++i)
        linear_[static_cast<std::size_t>(i)] =
            period_map(machine_.axes[static_cast<std::size_t>(i)].plant, h_, substeps_, period_[static_cast<std::size_t>(i)]);
    for (AxisVector* v : {&position_, &velocity_, &measured_position_, &measured_velocity_, &command_, &u_})
        v->setZero(q_);
    controller_->reset(machine_);
    reset(AxisVector::Zero(q_));
}

void Simulation::reset(const AxisVector& position, int first_segment, double first_arc) {
    if (position.size() != q_) throw Error("simulation: initial position needs one entry per axis");
    for (int i = 0; i < q_; ++i) states_[static_cast<std::size_t>(i)] = AxisPlantState{position[i], 0.0, 0.0};
    position_ = position;
    velocity_.setZero();
    steps_ = 0;
    rng_.seed(machine_.seed);
    noise_.reset();
    controller_->reset(machine_);
    true_foot_ = FootPoint{};
    true_foot_.segment = first_segment;
    true_foot_.s = first_arc;
    measured_foot_ = true_foot_;
    feet_equal_ = true;
}

Vector3 Simulation::embed(const AxisVector& position) const {
    Vector3 p = fill_;
    for (int i = 0; i < q_; ++i) {
        const int c = machine_.axes[static_cast<std::size_t>(i)].path_coordinate;
        if (c >= 0) p[c] = position[i];
    }
    return p;
}

SimulationStatus Simulation::run(const Eigen::Ref<const RowMatrix>& reference, const Eigen::Ref<const RowMatrix>& tangent,
                                 const Eigen::Ref<const Eigen::VectorXi>& segment,
                                 const Eigen::Ref<const Eigen::VectorXd>& arc, long n, const SimulationOutput& out) {
    const long horizon = controller_->horizon();
    const long rows = reference.rows();
    if (n < 0) throw Error("simulation: negative step count");
    if (reference.cols() != q_ || tangent.cols() != q_)
        throw Error("simulation: reference and tangent need one column per axis (" + std::to_string(q_) + ")");
    if (rows < n + horizon || tangent.rows() != rows || segment.size() != rows || arc.size() != rows)
        throw Error("simulation: a chunk of n steps needs n + horizon rows of reference, tangent, segment and arc");
    if (path_) {
        for (long k = 0; k < rows; ++k)
            if (segment[k] < 0 || segment[k] >= path_->size()) throw Error("simulation: segment index out of range");
    }
    const bool want_foot = controller_->needs_foot() && path_;
    SimulationStatus status;
    ControlContext ctx;
    ctx.position = &measured_position_;
    ctx.velocity = &measured_velocity_;
    ctx.foot = &measured_foot_;
    ctx.path = path_.get();

    for (long k = 0; k < n; ++k) {
        const double t = time();
        // Sensors.
        for (int i = 0; i < q_; ++i) {
            const AxisConfig& axis = machine_.axes[static_cast<std::size_t>(i)];
            double p = states_[static_cast<std::size_t>(i)].p;
            if (axis.noise_std_mm > 0) p += axis.noise_std_mm * noise_(rng_);
            if (axis.encoder_resolution_mm > 0) p = axis.encoder_resolution_mm * std::round(p / axis.encoder_resolution_mm);
            measured_position_[i] = p;
            measured_velocity_[i] = states_[static_cast<std::size_t>(i)].v;
            position_[i] = states_[static_cast<std::size_t>(i)].p;
            velocity_[i] = states_[static_cast<std::size_t>(i)].v;
        }
        // True contour error of where the axes really are.
        double contour = std::numeric_limits<double>::quiet_NaN();
        if (path_) {
            true_foot_ = path_->track(embed(position_), true_foot_, segment[k], arc[k]);
            contour = true_foot_.distance;
            if (want_foot) {
                // With ideal sensors the measured position is the true one, and the same search
                // from the same previous foot point gives the same answer.
                feet_equal_ = feet_equal_ && measured_position_ == position_;
                measured_foot_ = feet_equal_ ? true_foot_
                                             : path_->track(embed(measured_position_), measured_foot_, segment[k], arc[k]);
            }
        }
        // Controller, then the P loops.
        ctx.k = steps_;
        ctx.time_s = t;
        ctx.reference = reference.data() + k * q_;
        ctx.tangent = tangent.data() + k * q_;
        ctx.segment = segment.data() + k;
        ctx.arc = arc.data() + k;
        ctx.rows = rows - k;
        u_.setZero();
        controller_->compute(ctx, u_);
        double worst = 0;
        bool finite = true;
        for (int i = 0; i < q_; ++i) {
            const AxisConfig& axis = machine_.axes[static_cast<std::size_t>(i)];
            const double e = reference(k, i) - measured_position_[i];
            double vc = axis.kp * e + u_[i];
            if (axis.command_limit_v > 0) vc = std::clamp(vc, -axis.command_limit_v, axis.command_limit_v);
            command_[i] = vc;
            worst = std::max(worst, std::abs(reference(k, i) - position_[i]));
            finite = finite && std::isfinite(vc) && std::isfinite(position_[i]) && std::isfinite(velocity_[i]);
        }
        if (!finite || worst > divergence_bound_mm) {
            status.diverged = true;
            status.step = steps_;
            status.time_s = t;
            std::ostringstream msg;
            if (!finite)
                msg << "the state or the command became non-finite";
            else
                msg << "the tracking error reached " << worst << " mm (bound " << divergence_bound_mm << " mm)";
            status.reason = msg.str();
            status.steps_done = k;
            return status;
        }
        if (out.position)
            for (int i = 0; i < q_; ++i) out.position[k * q_ + i] = position_[i];
        if (out.velocity)
            for (int i = 0; i < q_; ++i) out.velocity[k * q_ + i] = velocity_[i];
        if (out.command)
            for (int i = 0; i < q_; ++i) out.command[k * q_ + i] = command_[i];
        if (out.contour_error) out.contour_error[k] = contour;
        // Plant: hold Vc over the period, RK4 sub-steps.
        for (int i = 0; i < q_; ++i) {
            const AxisPlantParams& plant = machine_.axes[static_cast<std::size_t>(i)].plant;
            AxisPlantState& s = states_[static_cast<std::size_t>(i)];
            if (linear_[static_cast<std::size_t>(i)])
                advance(period_[static_cast<std::size_t>(i)], s, command_[i]);
            else
                for (int j = 0; j < substeps_; ++j) rk4_step(plant, s, command_[i], t + j * h_, h_);
        }
        ++steps_;
    }
    status.steps_done = n;
    return status;
}

}  // namespace contourlab
