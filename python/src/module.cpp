// The sdtk Python module: the library's errors as Python exceptions with the same messages,
// then one group of bindings per part (docs/python.md).
#include <Python.h>

#include "bindings.h"
#include "sdtk/model/error.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/riccati.h"

namespace sdtk::python {
namespace {

// Created once when the module is imported; owned by the module object afterwards.
PyObject* g_error = nullptr;
PyObject* g_input_error = nullptr;
PyObject* g_numerical_error = nullptr;

PyObject* new_exception(py::module_& m, const char* name, const char* doc, py::tuple bases) {
  PyObject* type = PyErr_NewExceptionWithDoc((std::string("sdtk.") + name).c_str(), doc, bases.ptr(), nullptr);
  if (!type) throw py::error_already_set();
  m.add_object(name, py::handle(type));
  return type;
}

// Raises `type(message)` with the failure's name as the attribute `failure` (None if absent).
void raise(PyObject* type, const char* message, py::object failure = py::none()) {
  py::object e = py::reinterpret_borrow<py::object>(type)(message);
  e.attr("failure") = failure;
  PyErr_SetObject(type, e.ptr());
}

void translate(std::exception_ptr p) {
  try {
    if (p) std::rethrow_exception(p);
  } catch (const sdtk::InputError& e) {
    raise(g_input_error, e.what());
  } catch (const sdtk::RiccatiError& e) {
    raise(g_numerical_error, e.what(), py::str(to_string(e.failure())));
  } catch (const sdtk::H2AssumptionError& e) {
    raise(g_numerical_error, e.what(), py::str(to_string(e.failure())));
  } catch (const sdtk::NumericalError& e) {
    raise(g_numerical_error, e.what());
  } catch (const sdtk::Error& e) {
    raise(g_error, e.what());
  }
}

}  // namespace
}  // namespace sdtk::python

PYBIND11_MODULE(_sdtk, m) {
  namespace py = pybind11;
  using namespace sdtk::python;
  m.doc() = "sdtk: sampled-data control (compiled part; import sdtk, not sdtk._sdtk)";
  py::module_ builtins = py::module_::import("builtins");
  g_error = new_exception(m, "Error", "Base of the errors sdtk raises.", py::make_tuple(builtins.attr("Exception")));
  g_input_error = new_exception(
      m, "InputError",
      "Bad input: a malformed or inconsistent file, a missing key, a wrong dimension, NaN. The message is the "
      "library's (it names the file and key, or the argument). Also a ValueError.",
      py::make_tuple(py::handle(g_error), builtins.attr("ValueError")));
  g_numerical_error = new_exception(
      m, "NumericalError",
      "A numerical precondition that does not hold (not stabilizable, eigenvalues on the stability boundary, an "
      "H2 assumption). `failure` names the condition for Riccati and H2 errors (else None). Also an "
      "ArithmeticError.",
      py::make_tuple(py::handle(g_error), builtins.attr("ArithmeticError")));
  py::register_exception_translator(&translate);
  add_model(m);
  add_synthesis(m);
  add_discretize(m);
  add_identify(m);
  add_runtime(m);
}
