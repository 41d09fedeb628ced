#include "contourlab/axis_model.hpp"

#include <cmath>
#include <string>

#include "contourlab/error.hpp"

namespace contourlab {

DiscreteAxisModel discretise(const DesignModel& model, double ts) {
    if (!(model.tau > 0) || !std::isfinite(model.tau))
        throw Error("design model: tau must be a positive number of seconds, got " + std::to_string(model.tau));
    if (!(model.kv > 0) || !std::isfinite(model.kv))
        throw Error("design model: kv must be positive, (mm/s)/V, got " + std::to_string(model.kv));
    if (!(ts > 0) || !std::isfinite(ts)) throw Error("control period ts must be positive, s");
    DiscreteAxisModel d;
    d.a = std::exp(-ts / model.tau);
    // tau (1 - a) loses digits when ts << tau; expm1 keeps them.
    const double one_minus_a = -std::expm1(-ts / model.tau);
    d.pv = model.tau * one_minus_a;
    d.bp = model.kv * (ts - d.pv);
    d.bv = model.kv * one_minus_a;
    return d;
}

}  // namespace contourlab
