// sdtk.StateSpace, sdtk.GeneralizedPlant, sdtk.qball (Table 3.1 and the subsystems of chapter 3)
// and the file readers and writers of model/io.h and model/qball_model.h.
#include <fmt/format.h>

#include "bindings.h"
#include "sdtk/model/error.h"
#include "sdtk/model/io.h"
#include "sdtk/model/qball_model.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/model/state_space.h"

namespace sdtk::python {
namespace {

using Eigen::MatrixXd;

StateSpace make_state_space(const py::object& A, const py::object& B, const py::object& C, const py::object& D,
                            double Ts) {
  StateSpace s;
  s.A = as_matrix(A, "A");
  s.B = as_matrix(B, "B");
  s.C = C.is_none() ? MatrixXd::Identity(s.A.rows(), s.A.rows()) : as_matrix(C, "C");
  s.D = D.is_none() ? MatrixXd::Zero(s.C.rows(), s.B.cols()) : as_matrix(D, "D");
  s.Ts = Ts;
  s.validate("StateSpace");
  return s;
}

// (A, B), (A, B, C) or (A, B, C, D) as a continuous system, as scipy.signal takes systems.
StateSpace state_space_from_tuple(const py::tuple& t) {
  if (t.size() < 2 || t.size() > 4)
    throw InputError(fmt::format("a system tuple is (A, B[, C[, D]]), got {} entries", t.size()));
  const py::object none = py::none();
  return make_state_space(t[0], t[1], t.size() > 2 ? py::object(t[2]) : none, t.size() > 3 ? py::object(t[3]) : none,
                          0.0);
}

GeneralizedPlant make_plant(const py::object& A, const py::object& B1, const py::object& B2, const py::object& C1,
                            const py::object& C2, const py::object& D11, const py::object& D12, const py::object& D21,
                            const py::object& D22, double Ts) {
  GeneralizedPlant g;
  g.A = as_matrix(A, "A");
  g.B1 = as_matrix(B1, "B1");
  g.B2 = as_matrix(B2, "B2");
  g.C1 = as_matrix(C1, "C1");
  g.C2 = as_matrix(C2, "C2");
  auto block = [](const py::object& v, const char* name, Eigen::Index r, Eigen::Index c) {
    return v.is_none() ? MatrixXd::Zero(r, c) : as_matrix(v, name);
  };
  g.D11 = block(D11, "D11", g.C1.rows(), g.B1.cols());
  g.D12 = block(D12, "D12", g.C1.rows(), g.B2.cols());
  g.D21 = block(D21, "D21", g.C2.rows(), g.B1.cols());
  g.D22 = block(D22, "D22", g.C2.rows(), g.B2.cols());
  g.Ts = Ts;
  g.validate("GeneralizedPlant");
  return g;
}

std::string describe(const StateSpace& s) {
  return fmt::format("StateSpace({} states, {} inputs, {} outputs, {})", s.states(), s.inputs(), s.outputs(),
                     s.is_discrete() ? fmt::format("Ts = {} s", s.Ts) : std::string("continuous"));
}

void add_state_space(py::module_& m) {
  py::class_<StateSpace>(m, "StateSpace",
                         "x' = A x + B u (or x[k+1] = A x[k] + B u[k] when Ts > 0), y = C x + D u.\n"
                         "Ts = 0 is continuous time, Ts > 0 the sample period in s. Unpacks as A, B, C, D.")
      .def(py::init(&make_state_space), py::arg("A"), py::arg("B"), py::arg("C") = py::none(),
           py::arg("D") = py::none(), py::arg("Ts") = 0.0,
           "C defaults to I, D to 0. Raises InputError unless the shapes agree, every entry is finite and Ts >= 0.")
      .def(py::init(&state_space_from_tuple), py::arg("system"), "From a tuple (A, B[, C[, D]]) (continuous).")
      .def_readwrite("A", &StateSpace::A)
      .def_readwrite("B", &StateSpace::B)
      .def_readwrite("C", &StateSpace::C)
      .def_readwrite("D", &StateSpace::D)
      .def_readwrite("Ts", &StateSpace::Ts, "sample period in s; 0 = continuous")
      .def_property_readonly("states", &StateSpace::states)
      .def_property_readonly("inputs", &StateSpace::inputs)
      .def_property_readonly("outputs", &StateSpace::outputs)
      .def_property_readonly("is_discrete", &StateSpace::is_discrete)
      .def("__iter__", [](const StateSpace& s) { return py::iter(py::make_tuple(s.A, s.B, s.C, s.D)); })
      .def("__repr__", &describe);
  py::implicitly_convertible<py::tuple, StateSpace>();

  py::class_<GeneralizedPlant>(m, "GeneralizedPlant",
                               "The generalized plant (5.7) of the H2 problem:\n"
                               "  x' = A x + B1 w + B2 u,  z = C1 x + D11 w + D12 u,  y = C2 x + D21 w + D22 u\n"
                               "(w disturbances, u controls, z performance outputs, y measurements).")
      .def(py::init(&make_plant), py::arg("A"), py::arg("B1"), py::arg("B2"), py::arg("C1"), py::arg("C2"),
           py::arg("D11") = py::none(), py::arg("D12") = py::none(), py::arg("D21") = py::none(),
           py::arg("D22") = py::none(), py::arg("Ts") = 0.0, "The D blocks default to 0. Raises InputError on shapes.")
      .def_readwrite("A", &GeneralizedPlant::A)
      .def_readwrite("B1", &GeneralizedPlant::B1)
      .def_readwrite("B2", &GeneralizedPlant::B2)
      .def_readwrite("C1", &GeneralizedPlant::C1)
      .def_readwrite("C2", &GeneralizedPlant::C2)
      .def_readwrite("D11", &GeneralizedPlant::D11)
      .def_readwrite("D12", &GeneralizedPlant::D12)
      .def_readwrite("D21", &GeneralizedPlant::D21)
      .def_readwrite("D22", &GeneralizedPlant::D22)
      .def_readwrite("Ts", &GeneralizedPlant::Ts)
      .def_property_readonly("states", &GeneralizedPlant::states)
      .def("as_state_space", &GeneralizedPlant::as_state_space, "The plant from [w; u] to [z; y] as one StateSpace.")
      .def("__repr__", [](const GeneralizedPlant& g) {
        return fmt::format("GeneralizedPlant({} states, {} w, {} u, {} z, {} y, Ts = {} s)", g.states(),
                           g.disturbances(), g.controls(), g.performance_outputs(), g.measurements(), g.Ts);
      });

  m.def(
      "closed_loop", &closed_loop, py::arg("plant"), py::arg("controller"),
      "The closed loop (5.61)-(5.62) of a GeneralizedPlant with the controller xk' = Ak xk + Bk y, u = Ck xk + Dk y:\n"
      "state [x; xk], input w, output z. Requires D22 = 0 and equal sample periods (InputError).");
}

void add_qball(py::module_& m) {
  py::module_ q = m.def_submodule("qball",
                                  "The Quanser QBall-X4 of the thesis (chapter 3), SI units.\n"
                                  "States [X, X', theta, theta', v_theta, Y, Y', phi, phi', v_phi, Z, Z', "
                                  "v_z, psi, psi'], inputs [u_theta, u_phi, u_z, u_psi] (PWM).");
  py::class_<qball::Parameters>(q, "Parameters", "Table 3.1 (SI units); every field defaults to the thesis value.")
      .def(py::init<>())
      .def_readwrite("Kf", &qball::Parameters::Kf, "thrust gain, N per PWM unit")
      .def_readwrite("Ky", &qball::Parameters::Ky, "reaction torque gain, N m per PWM unit")
      .def_readwrite("delta", &qball::Parameters::delta, "motor bandwidth, rad/s")
      .def_readwrite("m", &qball::Parameters::m, "mass, kg")
      .def_readwrite("l", &qball::Parameters::l, "arm length, m")
      .def_readwrite("Ixx", &qball::Parameters::Ixx, "kg m^2")
      .def_readwrite("Iyy", &qball::Parameters::Iyy, "kg m^2")
      .def_readwrite("Izz", &qball::Parameters::Izz, "kg m^2")
      .def_readwrite("g", &qball::Parameters::g, "m/s^2")
      .def("hover_command", &qball::Parameters::hover_command, "per-rotor command that holds hover, m g / (4 Kf)")
      .def(
          "validate", [](const qball::Parameters& p) { p.validate(); }, "InputError unless all finite and > 0")
      .def("__repr__", [](const qball::Parameters& p) {
        return fmt::format("Parameters(Kf={}, Ky={}, delta={}, m={}, l={}, Ixx={}, Iyy={}, Izz={}, g={})", p.Kf, p.Ky,
                           p.delta, p.m, p.l, p.Ixx, p.Iyy, p.Izz, p.g);
      });
  const auto p0 = qball::Parameters{};
  q.def("x_position", &qball::x_position, py::arg("p") = p0,
        "X subsystem (3.32): states [X, X', theta, theta', v_theta], input u_theta, C = I5.");
  q.def("y_position", &qball::y_position, py::arg("p") = p0, "Y subsystem (3.29): [Y, Y', phi, phi', v_phi], u_phi.");
  q.def("altitude", &qball::altitude, py::arg("p") = p0, "Altitude (3.31) about hover: [Z, Z', v_z], u_z.");
  q.def("yaw", &qball::yaw, py::arg("p") = p0, "Yaw (3.30): [psi, psi'], u_psi.");
  q.def("decoupled", &qball::decoupled, py::arg("p") = p0, "The four subsystems block diagonal (15 states, 4 inputs).");
  q.def(
      "h2_seed_plant", [](const qball::Parameters& p) { return qball::h2_seed_plant(p); }, py::arg("p") = p0,
      "The generalized plant (5.81)-(5.83) of the thesis H2 design on the X subsystem (wind filter, W1, W2 = 0.01 I5,\n"
      "U2 = 0.01, X and theta measured).");
  q.def("nonlinear_rhs", &qball::nonlinear_rhs, py::arg("p"), py::arg("x"), py::arg("u"),
        "dx/dt of the nonlinear model (3.16) with the actuator lag (3.26), absolute commands u (15 states, 4 inputs).");
  q.def("hover", &qball::hover, py::arg("p") = p0, py::arg("X") = 0.0, py::arg("Y") = 0.0, py::arg("Z") = 0.0,
        "The hover equilibrium (x, u) at a position (m): nonlinear_rhs(p, x, u) = 0.");
}

void add_files(py::module_& m) {
  m.def("load_plant", &load_state_space, py::arg("path"),
        "A plant file (YAML/JSON): A, B required; C (default I), D (default 0), Ts (s, default 0). Raises InputError\n"
        "naming the file and key (or line) when something is wrong.");
  m.def("load_generalized_plant", &load_generalized_plant, py::arg("path"),
        "A generalized plant file: A, B1, B2, C1, C2 required; D11, D12, D21, D22 default to 0; Ts.");
  m.def("is_generalized_plant_file", &is_generalized_plant_file, py::arg("path"));
  py::class_<ControllerFile>(m, "ControllerFile", "A controller (StateSpace of Ak, Bk, Ck, Dk, Ts) and its provenance.")
      .def(py::init<>())
      .def_readwrite("controller", &ControllerFile::controller)
      .def_readwrite("provenance", &ControllerFile::provenance);
  m.def("load_controller", &load_controller, py::arg("path"),
        "A controller file (sdtk lqr/h2 --out): xk' = Ak xk + Bk y, u = Ck xk + Dk y, Ts (0: continuous), provenance.");
  m.def(
      "save_controller",
      [](const std::string& path, const StateSpace& k, const std::map<std::string, std::string>& prov) {
        save_controller(path, ControllerFile{k, prov});
      },
      py::arg("path"), py::arg("controller"), py::arg("provenance") = std::map<std::string, std::string>{},
      "Writes a controller file that load_controller and the sdtk commands read (17 significant digits).");
  m.def(
      "load_model", [](const std::string& path) { return load_qball_parameters(path); }, py::arg("path"),
      "A QBall-X4 model file (examples/qball_x4.yaml, sdtk identify --out): `parameters` with any of Kf, Ky, delta, m,\n"
      "l, Ixx, Iyy, Izz, g; absent ones keep Table 3.1.");
  m.def(
      "save_model",
      [](const std::string& path, const qball::Parameters& p, const std::map<std::string, std::string>& prov) {
        save_qball_parameters(path, p, prov);
      },
      py::arg("path"), py::arg("parameters"), py::arg("provenance") = std::map<std::string, std::string>{},
      "Writes a model file that load_model reads.");
}

}  // namespace

void add_model(py::module_& m) {
  add_state_space(m);
  add_qball(m);
  add_files(m);
}

}  // namespace sdtk::python
