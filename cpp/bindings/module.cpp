// The Python module contourlab._core: the C++ core's types and calls, numpy in and out.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <string>

#include "contourlab/contourlab.hpp"

namespace py = pybind11;
using namespace contourlab;

// The concrete controllers, in controllers.cpp.
void bind_controllers(py::module_& m);

namespace {

using IntArray = py::array_t<int, py::array::c_style | py::array::forcecast>;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

Path path_from_columns(const py::array_t<std::int8_t, py::array::c_style | py::array::forcecast>& motion,
                       const DoubleArray& start, const DoubleArray& end, const DoubleArray& center,
                       const py::array_t<std::int8_t, py::array::c_style | py::array::forcecast>& normal_axis,
                       const IntArray& turns) {
    const py::ssize_t n = motion.size();
    auto check3 = [n](const DoubleArray& a, const char* name) {
        if (a.ndim() != 2 || a.shape(0) != n || a.shape(1) != 3)
            throw Error(std::string("path: ") + name + " must have shape (n, 3)");
    };
    check3(start, "start");
    check3(end, "end");
    check3(center, "center");
    if (normal_axis.size() != n || turns.size() != n) throw Error("path: normal_axis and turns need one entry per block");
    const auto m = motion.unchecked<1>();
    const auto s = start.unchecked<2>();
    const auto e = end.unchecked<2>();
    const auto c = center.unchecked<2>();
    const auto ax = normal_axis.unchecked<1>();
    const auto tu = turns.unchecked<1>();
    std::vector<Segment> segments;
    segments.reserve(static_cast<std::size_t>(n));
    for (py::ssize_t i = 0; i < n; ++i) {
        const Vector3 a(s(i, 0), s(i, 1), s(i, 2));
        const Vector3 b(e(i, 0), e(i, 1), e(i, 2));
        const int kind = m(i);
        if (kind == 2 || kind == 3) {
            try {
                segments.push_back(Segment::make_arc(a, b, Vector3(c(i, 0), c(i, 1), c(i, 2)), ax(i), kind == 2, tu(i)));
            } catch (const Error& err) {
                throw Error("path: block " + std::to_string(i) + ": " + err.what());
            }
        } else if (kind == 0 || kind == 1) {
            segments.push_back(Segment::make_line(a, b));
        } else {
            segments.push_back(Segment::make_line(a, a));  // dwell or stop: stands still
        }
    }
    return Path(std::move(segments));
}

template <class F>
DoubleArray evaluate(const Path& path, const IntArray& segment, const DoubleArray& s, F&& f) {
    if (segment.size() != s.size()) throw Error("path: segment and s need the same length");
    const py::ssize_t n = segment.size();
    DoubleArray out({n, py::ssize_t(3)});
    auto o = out.mutable_unchecked<2>();
    const int* seg = segment.data();
    const double* arc = s.data();
    for (py::ssize_t i = 0; i < n; ++i)
        if (seg[i] < 0 || seg[i] >= path.size()) throw Error("path: segment index out of range");
    {
        py::gil_scoped_release release;
        for (py::ssize_t i = 0; i < n; ++i) {
            const Vector3 v = f(path.segment(seg[i]), arc[i]);
            o(i, 0) = v[0];
            o(i, 1) = v[1];
            o(i, 2) = v[2];
        }
    }
    return out;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
    m.doc() = "contourlab's C++ core: axis models, plants, exact path geometry and the fixed-rate simulation loop.";
    m.attr("__version__") = kVersion;
    m.attr("MAX_AXES") = kMaxAxes;
    py::register_exception<Error>(m, "CoreError", PyExc_ValueError);

    py::class_<DesignModel>(m, "DesignModel", "First-order velocity loop tau v' + v = kv Vc the controller believes.")
        .def(py::init([](double tau, double kv) { return DesignModel{tau, kv}; }), py::arg("tau"), py::arg("kv"))
        .def_readwrite("tau", &DesignModel::tau, "time constant, s")
        .def_readwrite("kv", &DesignModel::kv, "gain, (mm/s)/V");

    py::class_<DiscreteAxisModel>(m, "DiscreteAxisModel",
                                  "Exact ZOH discretisation: p+ = p + pv v + bp Vc, v+ = a v + bv Vc.")
        .def_readonly("a", &DiscreteAxisModel::a)
        .def_readonly("pv", &DiscreteAxisModel::pv)
        .def_readonly("bp", &DiscreteAxisModel::bp)
        .def_readonly("bv", &DiscreteAxisModel::bv);
    m.def("discretise", &discretise, py::arg("model"), py::arg("ts"),
          "Exact zero-order-hold discretisation of a design model over ts seconds.");

    py::enum_<PlantOrder>(m, "PlantOrder").value("first", PlantOrder::first).value("second", PlantOrder::second);

    py::class_<AxisPlantParams>(m, "AxisPlantParams", "The simulated truth of one axis's velocity loop.")
        .def(py::init<>())
        .def_readwrite("order", &AxisPlantParams::order)
        .def_readwrite("kv", &AxisPlantParams::kv, "(mm/s)/V")
        .def_readwrite("wn", &AxisPlantParams::wn, "rad/s")
        .def_readwrite("zeta", &AxisPlantParams::zeta)
        .def_readwrite("tau", &AxisPlantParams::tau, "s (first-order plant)")
        .def_readwrite("coulomb_v", &AxisPlantParams::coulomb_v, "Coulomb friction, V")
        .def_readwrite("viscous_v_per_mm_s", &AxisPlantParams::viscous_v_per_mm_s, "viscous friction, V/(mm/s)")
        .def_readwrite("load_step_v", &AxisPlantParams::load_step_v, "step load, V")
        .def_readwrite("load_step_time_s", &AxisPlantParams::load_step_time_s, "step load start, s")
        .def_readwrite("load_sine_v", &AxisPlantParams::load_sine_v, "sinusoidal load amplitude, V")
        .def_readwrite("load_sine_hz", &AxisPlantParams::load_sine_hz, "sinusoidal load frequency, Hz");

    m.def(
        "integrate_plant",
        [](const AxisPlantParams& params, double vc, double duration, double h, std::array<double, 3> state) {
            validate(params);
            if (!(h > 0) || !(duration >= 0)) throw Error("integrate_plant: h must be positive, duration >= 0");
            AxisPlantState s{state[0], state[1], state[2]};
            const long n = std::lround(duration / h);
            for (long i = 0; i < n; ++i) rk4_step(params, s, vc, i * h, h);
            return std::array<double, 3>{s.p, s.v, s.a};
        },
        py::arg("params"), py::arg("vc"), py::arg("duration"), py::arg("h"), py::arg("state") = std::array<double, 3>{0, 0, 0},
        "Integrate one axis under a constant command vc (V) for duration s by RK4 steps of h s;\n"
        "returns the final (position mm, velocity mm/s, acceleration mm/s^2).");

    py::class_<AxisConfig>(m, "AxisConfig", "One servo axis of a machine.")
        .def(py::init<>())
        .def_property(
            "name", [](const AxisConfig& a) { return std::string(1, a.name); },
            [](AxisConfig& a, const std::string& s) {
                if (s.size() != 1) throw Error("axis name must be one letter");
                a.name = s[0];
            })
        .def_readwrite("path_coordinate", &AxisConfig::path_coordinate, "0 X, 1 Y, 2 Z, -1 none")
        .def_readwrite("kp", &AxisConfig::kp, "position-loop gain, V/mm")
        .def_readwrite("plant", &AxisConfig::plant)
        .def_readwrite("design", &AxisConfig::design)
        .def_readwrite("encoder_resolution_mm", &AxisConfig::encoder_resolution_mm)
        .def_readwrite("command_limit_v", &AxisConfig::command_limit_v)
        .def_readwrite("noise_std_mm", &AxisConfig::noise_std_mm);

    py::class_<MachineModel>(m, "MachineModel", "A machine as the simulation sees it.")
        .def(py::init<>())
        .def_readwrite("axes", &MachineModel::axes)
        .def_readwrite("ts", &MachineModel::ts, "control period, s")
        .def_readwrite("substep", &MachineModel::substep, "longest RK4 sub-step, s")
        .def_readwrite("seed", &MachineModel::seed)
        .def("validate", &MachineModel::validate)
        .def_property_readonly("substeps", &MachineModel::substeps);

    py::class_<Segment>(m, "Segment", "One exact path segment, parametrised by arc length (mm).")
        .def_static("line", &Segment::make_line, py::arg("start"), py::arg("end"))
        .def_static("arc", &Segment::make_arc, py::arg("start"), py::arg("end"), py::arg("center"), py::arg("normal_axis"),
                    py::arg("clockwise"), py::arg("extra_turns") = 0)
        .def_property_readonly("is_arc", [](const Segment& s) { return s.kind == SegmentKind::arc; })
        .def_readonly("start", &Segment::start)
        .def_readonly("end", &Segment::end)
        .def_readonly("length", &Segment::length, "mm")
        .def_readonly("radius", &Segment::radius, "mm")
        .def_readonly("sweep", &Segment::sweep, "signed swept angle, rad")
        .def_readonly("rise", &Segment::rise, "mm along the normal")
        .def("point", &Segment::point, py::arg("s"))
        .def("tangent", &Segment::tangent, py::arg("s"))
        .def("closest", &Segment::closest, py::arg("p"), py::arg("s_hint") = 0.0);

    py::class_<FootPoint>(m, "FootPoint", "Nearest path point: segment, arc length in it (mm), point, distance (mm).")
        .def_readonly("segment", &FootPoint::segment)
        .def_readonly("s", &FootPoint::s)
        .def_readonly("point", &FootPoint::point)
        .def_readonly("distance", &FootPoint::distance);

    py::class_<Path, std::shared_ptr<Path>>(m, "Path", "The exact programmed path, one segment per program block.")
        .def(py::init<std::vector<Segment>>(), py::arg("segments"))
        .def_static("from_columns", &path_from_columns, py::arg("motion"), py::arg("start"), py::arg("end"),
                    py::arg("center"), py::arg("normal_axis"), py::arg("turns"),
                    "Build from a Program's columns (motion kinds 0 G0, 1 G1, 2 G2, 3 G3, others stand still).")
        .def("__len__", &Path::size)
        .def("segment", &Path::segment, py::arg("index"), py::return_value_policy::copy)
        .def_property_readonly("length", &Path::length, "total length, mm")
        .def_property_readonly("lengths",
                               [](const Path& p) {
                                   DoubleArray out(p.size());
                                   auto o = out.mutable_unchecked<1>();
                                   for (int i = 0; i < p.size(); ++i) o(i) = p.segment(i).length;
                                   return out;
                               },
                               "length of every segment, mm")
        .def(
            "points",
            [](const Path& p, const IntArray& seg, const DoubleArray& s) {
                return evaluate(p, seg, s, [](const Segment& g, double a) { return g.point(a); });
            },
            py::arg("segment"), py::arg("s"), "Points (n, 3) at arc lengths s (mm) within the given segments.")
        .def(
            "tangents",
            [](const Path& p, const IntArray& seg, const DoubleArray& s) {
                return evaluate(p, seg, s, [](const Segment& g, double a) { return g.tangent(a); });
            },
            py::arg("segment"), py::arg("s"), "Unit tangents (n, 3) at arc lengths s within the given segments.")
        .def("nearest", &Path::nearest, py::arg("p"), py::arg("hint_segment") = 0, py::arg("hint_s") = 0.0,
             py::arg("window_mm") = 2.0, "Nearest path point to p, searched locally around the hint.")
        .def("track", &Path::track, py::arg("p"), py::arg("previous"), py::arg("reference_segment"),
             py::arg("reference_arc"), py::arg("window_mm") = 2.0,
             "Foot point of a moving point: nearest() from the previous foot, re-seeded from the reference.");

    py::class_<Controller, std::shared_ptr<Controller>>(m, "Controller", "A contouring controller.")
        .def_property_readonly("name", &Controller::name)
        .def_property_readonly("horizon", &Controller::horizon);
    bind_controllers(m);

    py::class_<SimulationStatus>(m, "SimulationStatus")
        .def_readonly("diverged", &SimulationStatus::diverged)
        .def_readonly("step", &SimulationStatus::step)
        .def_readonly("time_s", &SimulationStatus::time_s)
        .def_readonly("reason", &SimulationStatus::reason)
        .def_readonly("steps_done", &SimulationStatus::steps_done);

    py::class_<Simulation>(m, "Simulation", "The fixed-rate simulation of a machine under a controller along a path.")
        .def(py::init<MachineModel, std::shared_ptr<const Path>, std::shared_ptr<Controller>, const Vector3&>(),
             py::arg("machine"), py::arg("path"), py::arg("controller") = nullptr,
             py::arg("fill") = Vector3::Zero())
        .def("reset", &Simulation::reset, py::arg("position"), py::arg("first_segment") = 0, py::arg("first_arc") = 0.0,
             "Put the axes at rest at position (mm) and restart time.")
        .def_property_readonly("horizon", &Simulation::horizon)
        .def_property_readonly("steps_done", &Simulation::steps_done)
        .def_property_readonly("time", &Simulation::time, "simulated time, s")
        .def_readwrite("divergence_bound_mm", &Simulation::divergence_bound_mm)
        .def(
            "run",
            [](Simulation& sim, const Eigen::Ref<const RowMatrix>& reference, const Eigen::Ref<const RowMatrix>& tangent,
               const Eigen::Ref<const Eigen::VectorXi>& segment, const Eigen::Ref<const Eigen::VectorXd>& arc, long n) {
                const py::ssize_t q = sim.machine().axis_count();
                DoubleArray position({py::ssize_t(n), q}), velocity({py::ssize_t(n), q}), command({py::ssize_t(n), q});
                DoubleArray contour(n);
                SimulationOutput out{position.mutable_data(), velocity.mutable_data(), command.mutable_data(),
                                     contour.mutable_data()};
                SimulationStatus status;
                {
                    py::gil_scoped_release release;
                    status = sim.run(reference, tangent, segment, arc, n, out);
                }
                return py::make_tuple(status, position, velocity, command, contour);
            },
            py::arg("reference"), py::arg("tangent"), py::arg("segment"), py::arg("arc"), py::arg("n"),
            "Run n steps on a chunk of samples (n + horizon rows). Returns (status, position (n, q) mm,\n"
            "velocity (n, q) mm/s, command (n, q) V, contour_error (n,) mm); rows past status.steps_done are unset.");
}
