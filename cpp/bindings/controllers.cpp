// Bindings of the concrete contouring controllers (the base class is bound in module.cpp).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>

#include "contourlab/contourlab.hpp"

namespace py = pybind11;
using namespace contourlab;

void bind_controllers(py::module_& m) {
    py::class_<PController, Controller, std::shared_ptr<PController>>(m, "PController",
                                                                       "Independent-axis P control (no correction).")
        .def(py::init<>());
}
