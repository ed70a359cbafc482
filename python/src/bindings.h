#pragma once
// The pieces of the sdtk Python module (module.cpp), one function per part, and the helpers
// they share: matrix arguments from anything numpy converts, JSON results as Python objects.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace sdtk::python {

namespace py = pybind11;

void add_model(py::module_& m);
void add_synthesis(py::module_& m);
void add_discretize(py::module_& m);
void add_identify(py::module_& m);
void add_runtime(py::module_& m);

/// A 2-D float matrix from a numpy array, a nested list or a scalar (1 x 1). Throws
/// sdtk::InputError naming `what` for other shapes (a 1-D array of more than one value is
/// ambiguous between a row and a column).
Eigen::MatrixXd as_matrix(const py::handle& value, const std::string& what);
/// as_matrix, or an empty matrix (the library's "absent") for None.
Eigen::MatrixXd as_optional_matrix(const py::handle& value, const std::string& what);

/// A JSON document as Python objects: objects -> dict, numeric arrays -> numpy arrays (a list
/// of equal-length numeric rows -> 2-D; the eigenvalue/pole lists of [re, im] pairs under
/// `poles` and `eig` -> complex 1-D), null -> None, other arrays -> list.
py::object json_to_python(const nlohmann::json& j, const std::string& key = "");

}  // namespace sdtk::python
