// read_log, simulate_log and identify (identify/), when the identify part is built.
#include <fmt/format.h>

#include "bindings.h"
#include "sdtk/model/error.h"
#if SDTK_PYTHON_WITH_IDENTIFY
#include "sdtk/identify/fit.h"
#include "sdtk/identify/log.h"
#include "sdtk/identify/simulate.h"
#endif

namespace sdtk::python {

#if SDTK_PYTHON_WITH_IDENTIFY
namespace {

using namespace sdtk::identify;

// The column defaults of `sdtk identify`: time 1, command 2, output 3 (step logs: output 2).
LogSpec log_spec(const std::string& kind, const py::kwargs& kw) {
  LogSpec s;
  s.kind = log_kind_from_string(kind, "kind");
  s.input = s.has_input() ? "2" : "";
  s.output = s.has_input() ? "3" : "2";
  for (const auto& [key_handle, value] : kw) {
    const std::string key = py::str(key_handle);
    auto text = [&] { return py::str(value).cast<std::string>(); };
    auto number = [&] { return value.cast<double>(); };
    if (key == "time") s.time = text();
    else if (key == "input") s.input = text();
    else if (key == "output") s.output = text();
    else if (key == "time_scale") s.time_scale = number();
    else if (key == "input_scale") s.input_scale = number();
    else if (key == "input_offset") s.input_offset = number();
    else if (key == "output_scale") s.output_scale = number();
    else if (key == "output_offset") s.output_offset = number();
    else if (key == "from_s") s.from_s = number();
    else if (key == "to_s") s.to_s = number();
    else if (key == "input_unit") s.input_unit = text();
    else if (key == "output_unit") s.output_unit = text();
    else if (key == "step_command") s.step_command = number();
    else
      throw InputError(
          fmt::format("unknown log option '{}' (known: time, input, output, time_scale, input_scale, "
                      "input_offset, output_scale, output_offset, from_s, to_s, input_unit, output_unit, "
                      "step_command)",
                      key));
  }
  if (!s.has_input() && kw.contains("input")) throw InputError("input: a step log has no command column (kind='step')");
  return s;
}

std::vector<MotorLog> logs_from(const py::object& logs, const std::string& kind, const py::kwargs& kw) {
  std::vector<MotorLog> out;
  // One log (a path, an os.PathLike or a MotorLog) or a sequence of them.
  const bool single =
      py::isinstance<py::str>(logs) || py::hasattr(logs, "__fspath__") || py::isinstance<MotorLog>(logs);
  const py::list items = single ? py::list(py::make_tuple(logs)) : py::list(logs);
  for (const auto& item : items) {
    if (py::isinstance<MotorLog>(item)) {
      if (!kw.empty()) throw InputError("column options apply to log files, not to MotorLog objects");
      out.push_back(item.cast<MotorLog>());
    } else {
      out.push_back(read_log(py::str(py::module_::import("os").attr("fspath")(item)), log_spec(kind, kw)));
    }
  }
  return out;
}

py::dict identify_py(const py::object& logs, const std::string& kind, const std::optional<double>& delay_s,
                     const std::optional<double>& max_delay_s, const std::string& loss,
                     const std::optional<double>& max_relative_std, const py::kwargs& kw) {
  // As `sdtk identify --delay S --max-delay S` is refused: the bound of a search not made.
  if (delay_s && max_delay_s)
    throw InputError("identify: max_delay_s bounds the search of delay_s=None, not a fixed delay_s");
  const std::vector<MotorLog> l = logs_from(logs, kind, kw);
  FitOptions o;
  o.delay_s = delay_s;
  if (max_delay_s) o.max_delay_s = *max_delay_s;
  o.loss = loss_from_string(loss);
  if (max_relative_std) o.max_relative_std = *max_relative_std;
  FitResult r;
  {
    py::gil_scoped_release release;
    r = fit_motor(l, o);
  }
  return json_to_python(to_json(r)).cast<py::dict>();
}

}  // namespace

void add_identify(py::module_& m) {
  py::class_<MotorLog>(m, "MotorLog",
                       "One log in the units of the fit: name, kind, t (s), u (command; empty for a step\n"
                       "log), y (output).")
      .def_readonly("name", &MotorLog::name)
      .def_property_readonly("kind", [](const MotorLog& l) { return to_string(l.spec.kind); })
      .def_readonly("t", &MotorLog::t)
      .def_readonly("u", &MotorLog::u)
      .def_readonly("y", &MotorLog::y)
      .def("__len__", &MotorLog::size);
  m.def(
      "read_log",
      [](const std::string& path, const std::string& kind, const py::kwargs& kw) {
        return read_log(path, log_spec(kind, kw));
      },
      py::arg("path"), py::arg("kind") = "stand",
      R"(Reads a CSV log as `sdtk identify` does. kind: 'stand' (command, thrust), 'step' (output only),
'flight' (command, specific force). Keyword options as the command's flags: time, input, output
(header names or 1-based numbers; default 1, 2, 3, step logs output 2), time_scale, input_scale,
input_offset, output_scale, output_offset (command = input_scale * column + input_offset, same for
the output), from_s, to_s, input_unit, output_unit, step_command. InputError names file, line, column.)");
  m.def(
      "simulate_log",
      [](double delta, double Kf, double delay_s, double noise_std, double rate_hz, double duration_s,
         const std::string& excitation, std::uint64_t seed) {
        SimulationSpec s;
        s.delta = delta, s.Kf = Kf, s.delay_s = delay_s, s.noise_std = noise_std, s.rate_hz = rate_hz;
        s.duration_s = duration_s, s.excitation = excitation_from_string(excitation), s.seed = seed;
        return simulate_log(s);
      },
      py::arg("delta") = 15.0, py::arg("Kf") = 120.0, py::arg("delay_s") = 0.0, py::arg("noise_std") = 0.0,
      py::arg("rate_hz") = 100.0, py::arg("duration_s") = 5.0, py::arg("excitation") = "prbs", py::arg("seed") = 1,
      "A stand log of the rotor model Kf delta / (s + delta) (3.18) under steps, prbs or chirp, with white noise.");
  m.def("identify", &identify_py, py::arg("logs"), py::arg("kind") = "stand", py::arg("delay_s") = py::none(),
        py::arg("max_delay_s") = py::none(), py::arg("loss") = "squared", py::arg("max_relative_std") = py::none(),
        R"(Fits the rotor model y = Kf * lag(u) + offset, lag' = delta (u(t - delay) - lag), to one or several
logs (paths with the read_log keyword options, or MotorLog objects), delta and Kf shared, by Ceres
(output error, bounds delta, Kf > 0), with the covariance and identifiability of each parameter.
delay_s=None estimates the input delay in [0, max_delay_s] (default 0.1 s; refused beside a fixed
delay_s); loss 'squared', 'huber' or 'cauchy'.
Returns the structure of `sdtk identify --json` (docs/identify.md) as dicts and numpy arrays.)");
}

#else

void add_identify(py::module_&) {}  // the identify part is not built (SDTK_BUILD_IDENTIFY=OFF)

#endif

}  // namespace sdtk::python
