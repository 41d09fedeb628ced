#include "contourlab/foot_tracker.hpp"

#include <algorithm>

#include "contourlab/error.hpp"

namespace contourlab {

FootTracker::FootTracker(const Path* path, int lag_window_steps) : path_(path) {
    if (!path) throw Error("foot tracker: needs a path");
    if (lag_window_steps < 1) throw Error("foot tracker: the lag window must be at least one control step");
    history_.resize(static_cast<std::size_t>(lag_window_steps));
    reset(0, 0.0);
}

void FootTracker::reset(int first_segment, double first_arc) {
    next_ = 0;
    filled_ = 0;
    foot_ = FootPoint{};
    foot_.segment = first_segment;
    foot_.s = first_arc;
}

const FootPoint& FootTracker::update(const Vector3& p, int reference_segment, double reference_arc,
                                     const double* extra_p) {
    if (!path_ || path_->size() == 0) {
        foot_.distance = p.norm();
        return foot_;
    }
    const PathLocation reference{reference_segment, reference_arc};
    // The stretch's start: the previous foot, or where the reference was a lag window ago
    // if that is later (the oldest entry of the ring once it is full).
    PathLocation from{foot_.segment, foot_.s};
    if (filled_ == static_cast<int>(history_.size())) {
        const PathLocation& oldest = history_[static_cast<std::size_t>(next_)];
        if (path_->arc_length(oldest) > path_->arc_length(from)) from = oldest;
    }
    if (path_->arc_length(from) > path_->arc_length(reference)) from = reference;
    history_[static_cast<std::size_t>(next_)] = reference;
    next_ = (next_ + 1) % static_cast<int>(history_.size());
    filled_ = std::min(filled_ + 1, static_cast<int>(history_.size()));

    RoleMask roles = kAllRoles;
    if (path_->effective_role(reference_segment) == MotionRole::feed)
        roles = role_bit(MotionRole::feed) | role_bit(MotionRole::still);
    foot_ = path_->nearest_on_stretch(p, from, reference, roles, extra_p);
    return foot_;
}

}  // namespace contourlab
