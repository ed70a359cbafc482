// c2d, d2c, lqrd, kalmd and compare (discretize/).
#include <fmt/format.h>

#include "bindings.h"
#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/compare.h"
#include "sdtk/discretize/delay.h"
#include "sdtk/discretize/lqrd.h"
#include "sdtk/lab/qball_designs.h"
#include "sdtk/model/qball_model.h"

namespace sdtk::python {
namespace {

using Eigen::MatrixXd;

C2dOptions c2d_options(C2dMethod method, const std::optional<double>& prewarp) {
  if (prewarp && method != C2dMethod::kPrewarp)
    throw InputError(fmt::format("prewarp_rad_s applies to method 'prewarp' only, not '{}'", to_string(method)));
  return C2dOptions{prewarp.value_or(0.0)};
}

StateSpace c2d_py(const StateSpace& sys, double Ts, const std::string& method_name,
                  const std::optional<double>& prewarp, double delay_s) {
  const C2dMethod method = c2d_method_from_string(method_name);
  const C2dOptions options = c2d_options(method, prewarp);
  if (delay_s == 0.0) return c2d(sys, Ts, method, options);
  if (method != C2dMethod::kZoh)
    throw InputError(fmt::format("delay_s applies to method 'zoh' (exact for any delay), not '{}'", method_name));
  return zoh_with_input_delay(sys, Ts, delay_s);
}

StateSpace d2c_py(const StateSpace& sys, const std::string& method_name, const std::optional<double>& prewarp) {
  const C2dMethod method = c2d_method_from_string(method_name);
  return d2c(sys, method, c2d_options(method, prewarp));
}

void add_c2d(py::module_& m) {
  m.def("c2d", &c2d_py, py::arg("system"), py::arg("Ts"), py::arg("method") = "zoh",
        py::arg("prewarp_rad_s") = py::none(), py::arg("delay_s") = 0.0,
        R"(The discrete equivalent with period Ts (s) of a continuous system (a StateSpace or a tuple
(A, B[, C[, D]]) as scipy.signal.cont2discrete takes). Methods (T = Ts):
  zoh      Ad = e^{AT}, Bd = int_0^T e^{As} ds B (one exponential of [[A B],[0 0]] T)
  foh      triangle hold (MATLAB's realization)
  tustin   s = (2/T)(z - 1)/(z + 1)
  prewarp  s = (w / tan(wT/2))(z - 1)/(z + 1), w = prewarp_rad_s (0 < w < pi/T)
  matched  SISO pole-zero matching, DC gain kept;  impulse  h_d[k] = T h(kT) (D = 0)
  euler, backward-euler.
delay_s (zoh only) delays the input by any amount, exactly (modified z-transform; the state
grows by the held inputs). Returns a StateSpace with Ts set. InputError for bad arguments,
NumericalError when the map is singular.)");
  m.def("d2c", &d2c_py, py::arg("system"), py::arg("method") = "zoh", py::arg("prewarp_rad_s") = py::none(),
        R"(The continuous system whose c2d (same method) is the discrete `system`: zoh (principal matrix
logarithm; NumericalError for an eigenvalue at 0 or on the negative real axis), tustin, prewarp.)");
  m.def("poles", &poles, py::arg("system"), "Eigenvalues of A (complex array).");
  m.def("dc_gain", &dc_gain, py::arg("system"),
        "C (pI - A)^-1 B + D at p = 0 (continuous) or 1 (discrete); None with a pole there (an integrator).");
}

void add_direct(py::module_& m) {
  py::class_<LqrdDesign>(m, "LqrdDesign",
                         "K (u[k] = -K x[k]), X (x0' X x0 is the optimal continuous cost), eig (of\n"
                         "Ad - Bd K), the sampled plant and weights Ad, Bd, Qd, Rd, Nd, relative_residual.")
      .def_property_readonly("K", [](const LqrdDesign& d) { return d.riccati.K; })
      .def_property_readonly("X", [](const LqrdDesign& d) { return d.riccati.X; })
      .def_property_readonly("eig", [](const LqrdDesign& d) { return d.riccati.closed_loop_eigenvalues; })
      .def_property_readonly("relative_residual", [](const LqrdDesign& d) { return d.riccati.relative_residual; })
      .def_property_readonly("Ad", [](const LqrdDesign& d) { return d.sampled.Ad; })
      .def_property_readonly("Bd", [](const LqrdDesign& d) { return d.sampled.Bd; })
      .def_property_readonly("Qd", [](const LqrdDesign& d) { return d.sampled.Qd; })
      .def_property_readonly("Rd", [](const LqrdDesign& d) { return d.sampled.Rd; })
      .def_property_readonly("Nd", [](const LqrdDesign& d) { return d.sampled.Nd; });
  py::class_<KalmdDesign>(m, "KalmdDesign",
                          "Ad, Qd, Rd (the sampled noise model) and the DiscreteKalmanGain fields\n"
                          "L, M, P, Z, eig of dlqe(Ad, C, Qd, Rd).")
      .def_readonly("Ad", &KalmdDesign::Ad)
      .def_readonly("Qd", &KalmdDesign::Qd)
      .def_readonly("Rd", &KalmdDesign::Rd)
      .def_readonly("gain", &KalmdDesign::gain)
      .def_property_readonly("L", [](const KalmdDesign& d) { return d.gain.L; })
      .def_property_readonly("M", [](const KalmdDesign& d) { return d.gain.M; })
      .def_property_readonly("P", [](const KalmdDesign& d) { return d.gain.P; })
      .def_property_readonly("Z", [](const KalmdDesign& d) { return d.gain.Z; })
      .def_property_readonly("eig", [](const KalmdDesign& d) { return d.gain.estimator_eigenvalues; });
  m.def(
      "lqrd",
      [](const py::object& A, const py::object& B, const py::object& Q, const py::object& R, double Ts,
         const py::object& N) {
        return lqrd(as_matrix(A, "A"), as_matrix(B, "B"),
                    {as_matrix(Q, "Q"), as_matrix(R, "R"), as_optional_matrix(N, "N")}, Ts);
      },
      py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"), py::arg("Ts"), py::arg("N") = py::none(),
      R"(MATLAB's lqrd: the gain u[k] = -K x[k] that minimizes the continuous cost
int_0^inf (x'Q x + u'R u + 2 x'N u) dt over inputs held for Ts s (ZOH): dlqr(Ad, Bd, Qd, Rd, Nd) with
the weights sampled by Van Loan's method, [Qd Nd; Nd' Rd] = int_0^Ts e^{F's} [Q N; N' R] e^{Fs} ds,
F = [[A, B], [0, 0]]. Returns an LqrdDesign.)");
  m.def(
      "kalmd",
      [](const py::object& A, const py::object& C, const py::object& Qn, const py::object& Rn, double Ts,
         const py::object& G) {
        const MatrixXd a = as_matrix(A, "A");
        const MatrixXd g = G.is_none() ? MatrixXd::Identity(a.rows(), a.rows()) : as_matrix(G, "G");
        return kalmd(a, as_matrix(C, "C"), NoiseModel{g, as_matrix(Qn, "Qn"), as_matrix(Rn, "Rn"), {}}, Ts);
      },
      py::arg("A"), py::arg("C"), py::arg("Qn"), py::arg("Rn"), py::arg("Ts"), py::arg("G") = py::none(),
      R"(MATLAB's kalmd: discrete Kalman gains for x' = A x + B u + G w, y = C x + v sampled every Ts s,
with Qd = int_0^Ts e^{As} G Qn G' e^{A's} ds (Van Loan) and Rd = Rn / Ts. G defaults to I.
Returns a KalmdDesign.)");
}

// The provenance compare's JSON reports: Table 3.1's sources, "Python argument" for each value
// the caller's Parameters changed.
QballModel argument_model(const qball::Parameters& p) {
  QballModel m = default_qball_model();
  const qball::Parameters d;
  const std::pair<const char*, bool> changed[] = {{"Kf", p.Kf != d.Kf},
                                                  {"Ky", p.Ky != d.Ky},
                                                  {"delta", p.delta != d.delta},
                                                  {"m", p.m != d.m},
                                                  {"l", p.l != d.l},
                                                  {"Ixx", p.Ixx != d.Ixx},
                                                  {"Iyy", p.Iyy != d.Iyy},
                                                  {"Izz", p.Izz != d.Izz},
                                                  {"g", p.g != d.g},
                                                  {"motor_pwm_min", p.motor_pwm_min.has_value()},
                                                  {"motor_pwm_max", p.motor_pwm_max.has_value()}};
  for (const auto& [key, is_changed] : changed)
    if (is_changed) m.source[key] = "Python argument";
  m.parameters = p;
  return m;
}

// The designs compared: the QBall-X4 pair of `model`, or the one design of a user's plant (a
// StateSpace: LQR; a GeneralizedPlant: H2) simulated as its linear plant.
std::vector<CompareDesign> designs_of(const py::object& plant, const py::object& model, double rho,
                                      const std::optional<std::vector<double>>& x0) {
  if (plant.is_none()) {
    if (x0) throw InputError("compare: x0 applies to a plant given with plant=");
    const qball::Parameters p = model.is_none() ? qball::Parameters{} : model.cast<qball::Parameters>();
    return {lab::qball_lqr_design(p, rho), lab::qball_h2_design(p)};
  }
  if (!model.is_none()) throw InputError("compare: model (the QBall-X4 parameters) does not apply to plant=");
  CompareDesign d = py::isinstance<GeneralizedPlant>(plant) ? h2_design(plant.cast<GeneralizedPlant>())
                                                            : lqr_design(plant.cast<StateSpace>(), rho);
  if (x0) {
    if (x0->size() != static_cast<std::size_t>(d.plant.states()))
      throw InputError(fmt::format("compare: x0 has {} entries, the plant {} states", x0->size(), d.plant.states()));
    d.x0 = Eigen::Map<const Eigen::VectorXd>(x0->data(), static_cast<Eigen::Index>(x0->size()));
  }
  return {d};
}

py::dict compare_py(double rate_hz, const std::optional<std::vector<double>>& rates_hz, bool delay, bool simulate,
                    const std::optional<double>& duration_s, const std::optional<std::uint64_t>& seed,
                    const py::object& model, double rho, const py::object& plant,
                    const std::optional<std::vector<double>>& x0) {
  // As `sdtk compare --no-simulation` refuses --duration and --seed: nothing would use them.
  if (!simulate && duration_s)
    throw InputError("compare: duration_s sets the nonlinear simulation, which simulate=False skips");
  if (!simulate && seed) throw InputError("compare: seed seeds the nonlinear simulation, which simulate=False skips");
  CompareOptions o;
  o.lab_rate_hz = rate_hz;
  o.rates_hz = rates_hz ? *rates_hz : default_rates_hz(rate_hz);
  if (std::find(o.rates_hz.begin(), o.rates_hz.end(), rate_hz) == o.rates_hz.end()) o.rates_hz.push_back(rate_hz);
  o.computation_delay = delay;
  o.simulate = simulate;
  o.simulation_s = duration_s.value_or(15.0);
  o.seed = seed.value_or(1);
  const std::vector<CompareDesign> designs = designs_of(plant, model, rho, x0);
  if (plant.is_none())
    o.model_json = to_json(argument_model(model.is_none() ? qball::Parameters{} : model.cast<qball::Parameters>()));
  Comparison c;
  {
    py::gil_scoped_release release;  // compare() runs worker threads for seconds
    c = compare(designs, o);
  }
  return json_to_python(to_json(c)).cast<py::dict>();
}

}  // namespace

void add_discretize(py::module_& m) {
  add_c2d(m);
  add_direct(m);
  m.def("compare", &compare_py, py::arg("rate_hz") = 500.0, py::arg("rates_hz") = py::none(), py::arg("delay") = false,
        py::arg("simulate") = true, py::arg("duration_s") = py::none(), py::arg("seed") = py::none(),
        py::arg("model") = py::none(), py::arg("rho") = 1.0, py::arg("plant") = py::none(), py::arg("x0") = py::none(),
        R"(The method comparison of `sdtk compare --json` for the QBall-X4 designs of `model` (a
qball.Parameters, default Table 3.1: the chapter 4 LQR with R = rho and the chapter 5 H2
controller), or, with plant=, of a user's continuous plant as `sdtk compare --plant` does (a
StateSpace: LQR with Q = C'C, R = rho I; a GeneralizedPlant: its H2 controller), simulated as
the linear plant from x0 (default 0.5 on the first state): every discretization (zoh, tustin,
prewarp) and direct design (dlqr, lqrd, dh2, dh2c) at each rate in rates_hz (default: 10 Hz to
1 kHz, 4 per decade, plus rate_hz and 100 Hz; rate_hz is added when missing), with closed-loop
poles, spectral radius, the largest stable period Ts_max, the exact sampled-data cost and its
ratio to the continuous one, hybrid H2 norms, nonlinear simulations of duration_s (default 15 s)
with the disturbance and noise of seed (default 1) (simulate=False skips them and refuses both),
and the recommendation for rate_hz. delay=True puts one sample of computation delay in every
loop. Returns the same structure as the JSON (docs/compare.md): dicts and lists, numbers as
floats, poles as complex numpy arrays, missing values as None.)");
}

}  // namespace sdtk::python
