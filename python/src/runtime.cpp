// The flight file of the cascade (runtime/flight.h), when the runtime part is built: a user
// composes and checks the per-loop designs of `sdtk run attitude|position --flight` from Python.
#include <fmt/format.h>

#include "bindings.h"
#if SDTK_PYTHON_WITH_RUNTIME
#include "sdtk/model/error.h"
#include "sdtk/runtime/flight.h"
#endif

namespace sdtk::python {

#if SDTK_PYTHON_WITH_RUNTIME
namespace {

using runtime::CompensationSpec;
using runtime::FallbackSettings;
using runtime::FlightFile;
using runtime::kFlightLoops;

// The loop's index in kFlightLoops; an unknown name is refused with the valid ones.
std::size_t loop_index(const std::string& name) {
  for (std::size_t i = 0; i < kFlightLoops.size(); ++i)
    if (name == kFlightLoops[i]) return i;
  throw InputError("flight loop '" + name + "': use pitch, roll, yaw, x, y or altitude");
}

// A per-loop array as a dict keyed by loop name (flight-file order) and back; the dict must
// name every loop once, as the file does.
template <class T>
py::dict loops_as_dict(const std::array<T, 6>& values) {
  py::dict d;
  for (std::size_t i = 0; i < kFlightLoops.size(); ++i) d[kFlightLoops[i]] = values[i];
  return d;
}

template <class T>
std::array<T, 6> loops_from_dict(const std::map<std::string, T>& d, const char* what) {
  std::array<T, 6> values;
  for (const auto& [name, value] : d) values[loop_index(name)] = value;
  if (d.size() != kFlightLoops.size())
    throw InputError(std::string(what) + ": give all six loops (pitch, roll, yaw, x, y, altitude)");
  return values;
}

void add_fallback(py::module_& m) {
  py::class_<FallbackSettings>(m, "FallbackSettings",
                               "The flight file's `fallback:` (docs/runtime.md, Degradation); seconds, m/s, 1/s.")
      .def(py::init<>())
      .def_readwrite("hold_s", &FallbackSettings::hold_s, "position data lost: the last attitude set-point held")
      .def_readwrite("level_s", &FallbackSettings::level_s, "then level hover at the dead-reckoned position")
      .def_readwrite("descent_rate_m_s", &FallbackSettings::descent_rate_m_s, "then descend at this rate")
      .def_readwrite("max_age_s", &FallbackSettings::max_age_s, "a late sample is compensated up to this age")
      .def_readwrite("watchdog_s", &FallbackSettings::watchdog_s, "the vehicle stops after this long without a command")
      .def_readwrite("leveller_s", &FallbackSettings::leveller_s, "the vehicle's own leveller flies after this long")
      .def_readwrite("brake_gain_1_s", &FallbackSettings::brake_gain_1_s, "velocity brake without set-points")
      .def_readwrite("rejoin_s", &FallbackSettings::rejoin_s, "a restarted position node's reference ramp")
      .def("validate", &FallbackSettings::validate, "Raises InputError naming the first field out of range.")
      .def("__repr__", [](const FallbackSettings& f) {
        return fmt::format(
            "FallbackSettings(hold_s={}, level_s={}, descent_rate_m_s={}, max_age_s={}, watchdog_s={}, "
            "leveller_s={}, brake_gain_1_s={}, rejoin_s={})",
            f.hold_s, f.level_s, f.descent_rate_m_s, f.max_age_s, f.watchdog_s, f.leveller_s, f.brake_gain_1_s,
            f.rejoin_s);
      });
  py::class_<CompensationSpec>(m, "CompensationSpec",
                               "A delay-compensation model x+ = A x + B u, y = C x and its observer gain L "
                               "(empty: C = I).")
      .def(py::init([](const StateSpace& model, const py::object& L) {
             return CompensationSpec{model, as_optional_matrix(L, "L")};
           }),
           py::arg("model"), py::arg("L") = py::none())
      .def_readwrite("model", &CompensationSpec::model)
      .def_readwrite("L", &CompensationSpec::L);
}

void add_flight_file(py::module_& m) {
  py::class_<FlightFile>(m, "FlightFile",
                         "A cascade flight file (thesis section 5.6): the attitude node at inner_rate_hz on the\n"
                         "on-board channels (loops pitch, roll, yaw), the position node at outer_rate_hz on motion\n"
                         "capture (x, y, altitude), each loop a discrete ControllerFile with Ts = 1 / its node's\n"
                         "rate; optional delay-compensation models, the tilt set-point limit (rad) and the\n"
                         "fallback settings. validate() makes the checks load_flight and save_flight make.")
      .def(py::init<>())
      .def_readwrite("inner_rate_hz", &FlightFile::inner_rate_hz)
      .def_readwrite("outer_rate_hz", &FlightFile::outer_rate_hz)
      .def_property(
          "loops", [](const FlightFile& f) { return loops_as_dict(f.loops); },
          [](FlightFile& f, const std::map<std::string, ControllerFile>& d) { f.loops = loops_from_dict(d, "loops"); },
          "dict loop name -> ControllerFile (pitch, roll, yaw, x, y, altitude)")
      .def_property(
          "loop_files", [](const FlightFile& f) { return loops_as_dict(f.loop_files); },
          [](FlightFile& f, const std::map<std::string, std::string>& d) {
            f.loop_files = loops_from_dict(d, "loop_files");
          },
          "dict loop name -> controller file name, relative to the flight file")
      .def_readwrite("attitude_compensation", &FlightFile::attitude_compensation, "CompensationSpec or None")
      .def_readwrite("position_compensation", &FlightFile::position_compensation, "CompensationSpec or None")
      .def_readwrite("tilt_limit_rad", &FlightFile::tilt_limit_rad, "|theta_ref|, |phi_ref| at most this")
      .def_readwrite("fallback", &FlightFile::fallback)
      .def("attitude_controller", &FlightFile::attitude_controller,
           "pitch, roll, yaw block diagonal: 8 inputs (the IMU channels minus their references), 3 outputs\n"
           "[u_theta, u_phi, u_psi] (PWM), Ts = 1 / inner_rate_hz.")
      .def("position_controller", &FlightFile::position_controller,
           "x, y, altitude block diagonal: 3 inputs [X, Y, Z] - reference (m), 3 outputs [theta_ref, phi_ref]\n"
           "(rad) and u_z - hover (PWM), Ts = 1 / outer_rate_hz.")
      .def(
          "validate", [](const FlightFile& f) { f.validate("flight"); },
          "Raises InputError unless rates, loop sizes and periods, limits and fallback fit.");
  m.def("load_flight", &runtime::load_flight, py::arg("path"),
        "Reads and validates a flight file (examples/flight/flight.yaml); loop files are relative to it.\n"
        "Unknown or duplicate keys, a loop of the wrong size or period are refused (InputError naming\n"
        "the file, the key and the line), as `sdtk run` refuses them.");
  m.def("save_flight", &runtime::save_flight, py::arg("path"), py::arg("flight"),
        "Writes the flight file and each loop's controller file beside it under its loop_files name;\n"
        "nothing is written when validate() fails.");
}

}  // namespace

void add_runtime(py::module_& m) {
  add_fallback(m);
  add_flight_file(m);
}
#else
void add_runtime(py::module_&) {}  // the runtime part is not built (SDTK_BUILD_RUNTIME=OFF)
#endif

}  // namespace sdtk::python
