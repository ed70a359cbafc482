// Arguments and results: matrices from numpy (or lists, or scalars), JSON as dicts and arrays.
#include <pybind11/numpy.h>

#include <fmt/format.h>

#include "bindings.h"
#include "sdtk/model/error.h"

namespace sdtk::python {

Eigen::MatrixXd as_matrix(const py::handle& value, const std::string& what) {
  if (value.is_none()) throw InputError(fmt::format("{}: a matrix is required, got None", what));
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(value);
  } catch (const py::error_already_set&) {
    a = {};
  }
  if (!a) throw InputError(fmt::format("{}: not convertible to an array of floats", what));
  if (a.ndim() == 0 || (a.ndim() == 1 && a.shape(0) == 1)) return Eigen::MatrixXd::Constant(1, 1, *a.data());
  if (a.ndim() != 2)
    throw InputError(
        fmt::format("{}: a 2-D array is required, got {} dimension(s){}", what, a.ndim(),
                    a.ndim() == 1 ? " (for a column use x.reshape(-1, 1), for a row x.reshape(1, -1))" : ""));
  Eigen::MatrixXd m(a.shape(0), a.shape(1));
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) m(i, j) = a.at(i, j);
  return m;
}

Eigen::MatrixXd as_optional_matrix(const py::handle& value, const std::string& what) {
  return value.is_none() ? Eigen::MatrixXd() : as_matrix(value, what);
}

namespace {

bool all_numbers(const nlohmann::json& a) {
  for (const auto& x : a)
    if (!x.is_number()) return false;
  return true;
}

// Equal-length numeric rows: the column count, else -1.
long matrix_columns(const nlohmann::json& a) {
  long cols = -1;
  for (const auto& row : a) {
    if (!row.is_array() || !all_numbers(row)) return -1;
    if (cols >= 0 && static_cast<long>(row.size()) != cols) return -1;
    cols = static_cast<long>(row.size());
  }
  return cols;
}

py::object array_to_python(const nlohmann::json& a, const std::string& key) {
  if (a.empty()) return py::list();
  if (all_numbers(a)) {
    py::array_t<double> out(static_cast<py::ssize_t>(a.size()));
    for (std::size_t i = 0; i < a.size(); ++i) out.mutable_at(i) = a[i].get<double>();
    return out;
  }
  const long cols = matrix_columns(a);
  if (cols == 2 && (key == "poles" || key == "eig")) {
    py::array_t<std::complex<double>> out(static_cast<py::ssize_t>(a.size()));
    for (std::size_t i = 0; i < a.size(); ++i) out.mutable_at(i) = {a[i][0].get<double>(), a[i][1].get<double>()};
    return out;
  }
  if (cols > 0) {
    py::array_t<double> out({static_cast<py::ssize_t>(a.size()), static_cast<py::ssize_t>(cols)});
    for (std::size_t i = 0; i < a.size(); ++i)
      for (long j = 0; j < cols; ++j) out.mutable_at(i, j) = a[i][j].get<double>();
    return out;
  }
  py::list out;
  for (const auto& x : a) out.append(json_to_python(x, key));
  return out;
}

}  // namespace

py::object json_to_python(const nlohmann::json& j, const std::string& key) {
  switch (j.type()) {
    case nlohmann::json::value_t::null: return py::none();
    case nlohmann::json::value_t::boolean: return py::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_integer: return py::int_(j.get<std::int64_t>());
    case nlohmann::json::value_t::number_unsigned: return py::int_(j.get<std::uint64_t>());
    case nlohmann::json::value_t::number_float: return py::float_(j.get<double>());
    case nlohmann::json::value_t::string: return py::str(j.get<std::string>());
    case nlohmann::json::value_t::array: return array_to_python(j, key);
    case nlohmann::json::value_t::object: {
      py::dict d;
      for (const auto& [k, v] : j.items()) d[py::str(k)] = json_to_python(v, k);
      return d;
    }
    default: return py::none();
  }
}

}  // namespace sdtk::python
