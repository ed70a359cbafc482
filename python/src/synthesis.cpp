// care, dare, lqr, dlqr, lqe, dlqe, h2, h2norm (synthesis/) with their results as classes whose
// fields are numpy arrays; the Riccati problem file (load_riccati_problem).
#include <fmt/format.h>

#include <limits>

#include "bindings.h"
#include "sdtk/discretize/lqrd.h"
#include "sdtk/model/io.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/h2_lmi.h"
#include "sdtk/synthesis/kalman.h"
#include "sdtk/synthesis/lqr.h"
#include "sdtk/synthesis/lyapunov.h"
#include "sdtk/synthesis/riccati.h"
#include "sdtk/synthesis/riccati_problem.h"

namespace sdtk::python {
namespace {

using Eigen::MatrixXd;

constexpr const char* kCareDoc = R"(Stabilizing solution X of the continuous algebraic Riccati equation

    A'XE + E'XA - (E'XB + S) R^-1 (B'XE + S') + Q = 0,    K = R^-1 (B'XE + S'),

the gain of u = -K x (closed loop A - B K). S (n x m) defaults to 0, E (n x n) to I.
Ordered QZ of the extended Hamiltonian pencil with scaling and Newton refinement.
Preconditions: Q, R symmetric, R > 0, E nonsingular, (A, B) stabilizable, no pencil eigenvalue
on the imaginary axis; otherwise NumericalError (`failure` names which) or InputError (shapes).
Returns a RiccatiSolution (X, K, eig, relative_residual, rcond).)";

constexpr const char* kDareDoc = R"(Stabilizing solution X of the discrete algebraic Riccati equation

    A'XA - E'XE - (A'XB + S)(R + B'XB)^-1 (B'XA + S') + Q = 0,
    K = (R + B'XB)^-1 (B'XA + S'),

the gain of u[k] = -K x[k]. R may be singular as long as R + B'XB is not. Same preconditions as
care with the unit circle in place of the imaginary axis. Returns a RiccatiSolution.)";

RiccatiSolution care_py(const py::object& A, const py::object& B, const py::object& Q, const py::object& R,
                        const py::object& S, const py::object& E) {
  return care(as_matrix(A, "A"), as_matrix(B, "B"), as_matrix(Q, "Q"), as_matrix(R, "R"), as_optional_matrix(S, "S"),
              as_optional_matrix(E, "E"));
}

RiccatiSolution dare_py(const py::object& A, const py::object& B, const py::object& Q, const py::object& R,
                        const py::object& S, const py::object& E) {
  return dare(as_matrix(A, "A"), as_matrix(B, "B"), as_matrix(Q, "Q"), as_matrix(R, "R"), as_optional_matrix(S, "S"),
              as_optional_matrix(E, "E"));
}

LqrWeights weights(const py::object& Q, const py::object& R, const py::object& N) {
  return {as_matrix(Q, "Q"), as_matrix(R, "R"), as_optional_matrix(N, "N")};
}

NoiseModel noise(const py::object& G, const py::object& Qn, const py::object& Rn, const py::object& Nn) {
  return {as_matrix(G, "G"), as_matrix(Qn, "Qn"), as_matrix(Rn, "Rn"), as_optional_matrix(Nn, "Nn")};
}

void add_riccati(py::module_& m) {
  py::class_<RiccatiSolution>(m, "RiccatiSolution",
                              "X (stabilizing solution), K (gain, u = -K x), eig (closed-loop eigenvalues of\n"
                              "(A - B K, E)), relative_residual, rcond. Unpacks as K, X, eig (python-control's\n"
                              "K, S, E of lqr).")
      .def_readonly("X", &RiccatiSolution::X)
      .def_readonly("K", &RiccatiSolution::K)
      .def_readonly("eig", &RiccatiSolution::closed_loop_eigenvalues)
      .def_readonly("relative_residual", &RiccatiSolution::relative_residual,
                    "||F(X)||_F over the sum of the Frobenius norms of F's terms (~1e-15: full accuracy)")
      .def_readonly("rcond", &RiccatiSolution::rcond, "reciprocal condition estimate of the stable subspace basis U11")
      .def("__iter__",
           [](const RiccatiSolution& s) { return py::iter(py::make_tuple(s.K, s.X, s.closed_loop_eigenvalues)); });
  const auto none = py::none();
  m.def("care", &care_py, py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"), py::arg("S") = none,
        py::arg("E") = none, kCareDoc);
  m.def("dare", &dare_py, py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"), py::arg("S") = none,
        py::arg("E") = none, kDareDoc);
  m.def(
      "load_riccati_problem",
      [](const std::string& path) {
        const RiccatiProblem p = load_riccati_problem(path);
        py::dict d;
        d["A"] = p.A, d["B"] = p.B, d["Q"] = p.Q, d["R"] = p.R, d["S"] = p.S, d["E"] = p.E;
        return d;
      },
      py::arg("path"),
      "A Riccati problem file as a dict of A, B, Q, R, S (default 0), E (default I): care(**problem) solves it.");
  m.def(
      "lqr",
      [](const py::object& A, const py::object& B, const py::object& Q, const py::object& R, const py::object& N) {
        return lqr(as_matrix(A, "A"), as_matrix(B, "B"), weights(Q, R, N));
      },
      py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"), py::arg("N") = none,
      R"(Continuous LQR: u = -K x minimizing J = int_0^inf (x'Q x + u'R u + 2 x'N u) dt (thesis ch. 4),
through care(A, B, Q, R, S=N). Q - N R^-1 N' >= 0, R > 0. Returns a RiccatiSolution: K, X, eig = lqr(...).)");
  m.def(
      "dlqr",
      [](const py::object& A, const py::object& B, const py::object& Q, const py::object& R, const py::object& N) {
        return dlqr(as_matrix(A, "A"), as_matrix(B, "B"), weights(Q, R, N));
      },
      py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"), py::arg("N") = none,
      R"(Discrete LQR: u[k] = -K x[k] minimizing J = sum_k (x'Q x + u'R u + 2 x'N u), through
dare(A, B, Q, R, S=N): K = (R + B'XB)^-1 (B'XA + N'). R may be singular if R + B'XB is not.)");
}

void add_kalman(py::module_& m) {
  py::class_<KalmanGain>(m, "KalmanGain",
                         "L (x_hat' = A x_hat + B u + L (y - C x_hat - D u)), P (error covariance),\n"
                         "eig (of A - L C), relative_residual, rcond. Unpacks as L, P, eig.")
      .def_readonly("L", &KalmanGain::L)
      .def_readonly("P", &KalmanGain::P)
      .def_readonly("eig", &KalmanGain::estimator_eigenvalues)
      .def_readonly("relative_residual", &KalmanGain::relative_residual)
      .def_readonly("rcond", &KalmanGain::rcond)
      .def("__iter__", [](const KalmanGain& k) { return py::iter(py::make_tuple(k.L, k.P, k.estimator_eigenvalues)); });
  py::class_<DiscreteKalmanGain>(m, "DiscreteKalmanGain",
                                 "Both forms of the discrete Kalman filter:\n"
                                 "  predictor  x[k+1|k] = A x[k|k-1] + B u[k] + L (y[k] - C x[k|k-1] - D u[k])\n"
                                 "  current    x[k|k]   = x[k|k-1] + M (y[k] - C x[k|k-1] - D u[k])\n"
                                 "P a priori and Z a posteriori error covariance, eig of A - L C.")
      .def_readonly("L", &DiscreteKalmanGain::L)
      .def_readonly("M", &DiscreteKalmanGain::M)
      .def_readonly("P", &DiscreteKalmanGain::P)
      .def_readonly("Z", &DiscreteKalmanGain::Z)
      .def_readonly("eig", &DiscreteKalmanGain::estimator_eigenvalues)
      .def_readonly("relative_residual", &DiscreteKalmanGain::relative_residual)
      .def_readonly("rcond", &DiscreteKalmanGain::rcond);
  const auto none = py::none();
  m.def(
      "lqe",
      [](const py::object& A, const py::object& G, const py::object& C, const py::object& Qn, const py::object& Rn,
         const py::object& Nn) { return lqe(as_matrix(A, "A"), as_matrix(C, "C"), noise(G, Qn, Rn, Nn)); },
      py::arg("A"), py::arg("G"), py::arg("C"), py::arg("Qn"), py::arg("Rn"), py::arg("Nn") = none,
      R"(Continuous steady-state Kalman gain (MATLAB/python-control lqe argument order) for
x' = A x + B u + G w, y = C x + D u + v, E[ww'] = Qn, E[vv'] = Rn, E[wv'] = Nn:
L = (P C' + G Nn) Rn^-1 with P the stabilizing solution of the dual CARE. Rn > 0, (C, A)
detectable. Returns a KalmanGain: L, P, eig = lqe(...).)");
  m.def(
      "dlqe",
      [](const py::object& A, const py::object& G, const py::object& C, const py::object& Qn, const py::object& Rn,
         const py::object& Nn) { return dlqe(as_matrix(A, "A"), as_matrix(C, "C"), noise(G, Qn, Rn, Nn)); },
      py::arg("A"), py::arg("G"), py::arg("C"), py::arg("Qn"), py::arg("Rn"), py::arg("Nn") = none,
      R"(Discrete steady-state Kalman gains: L = (A P C' + G Nn)(C P C' + Rn)^-1 (predictor) and
M = P C' (C P C' + Rn)^-1 (current estimator), P from the dual DARE. Returns a DiscreteKalmanGain.)");
}

// The plant h2() designs for: the seed plant by default, sampled by ZOH when Ts > 0.
GeneralizedPlant h2_plant(const std::optional<GeneralizedPlant>& plant, double Ts,
                          const std::optional<qball::Parameters>& p) {
  if (plant && p) throw InputError("h2: model (the QBall-X4 parameters of the seed plant) does not apply to plant=");
  GeneralizedPlant g = plant ? *plant : qball::h2_seed_plant(p.value_or(qball::Parameters{}));
  if (Ts < 0 || !std::isfinite(Ts)) throw InputError(fmt::format("h2: Ts = {} must be a finite period >= 0 s", Ts));
  if (Ts > 0 && g.is_discrete() && Ts != g.Ts)
    throw InputError(fmt::format("h2: the plant is discrete with Ts = {} s, but Ts = {} was given", g.Ts, Ts));
  if (Ts > 0 && !g.is_discrete()) g = zoh_generalized_plant(g, Ts);
  return g;
}

py::object h2_py(const std::optional<GeneralizedPlant>& plant, double Ts, const std::string& method,
                 const std::optional<std::string>& form, const std::optional<qball::Parameters>& p) {
  const GeneralizedPlant g = h2_plant(plant, Ts, p);
  if (form && *form != "predictor" && *form != "current")
    throw InputError(fmt::format("h2: form '{}' must be 'predictor' or 'current'", *form));
  if (form && !g.is_discrete())
    throw InputError("h2: form applies to discrete plants (give Ts > 0 or a plant with Ts > 0)");
  if (method == "lmi") {
    if (form) throw InputError("h2: form is a Riccati design (method='riccati')");
    return py::cast(h2_lmi(g));
  }
  if (method != "riccati") throw InputError(fmt::format("h2: method '{}' must be 'riccati' or 'lmi'", method));
  return py::cast(h2_synthesis(g, form == "current" ? DiscreteH2Form::kCurrent : DiscreteH2Form::kPredictor));
}

void add_h2(py::module_& m) {
  py::class_<H2Design>(m, "H2Design",
                       "controller (StateSpace Ak = A + B2 F + L C2, Bk = -L, Ck = F, Dk = 0; current form Dk = L0),\n"
                       "F, L, L0, gamma (||T_zw||_2 from the closed-loop Gramian), gamma_riccati (from the Riccati\n"
                       "formula), X and Y (the two Riccati solutions), eig (closed loop), residual_X, residual_Y.")
      .def_readonly("controller", &H2Design::controller)
      .def_readonly("F", &H2Design::F)
      .def_readonly("L", &H2Design::L)
      .def_readonly("L0", &H2Design::L0)
      .def_readonly("gamma", &H2Design::gamma)
      .def_readonly("gamma_riccati", &H2Design::gamma_riccati)
      .def_property_readonly("X", [](const H2Design& d) { return d.x.X; })
      .def_property_readonly("Y", [](const H2Design& d) { return d.y.X; })
      .def_property_readonly("residual_X", [](const H2Design& d) { return d.x.relative_residual; })
      .def_property_readonly("residual_Y", [](const H2Design& d) { return d.y.relative_residual; })
      .def_readonly("eig", &H2Design::closed_loop_eigenvalues)
      .def_readonly("loop_shifted", &H2Design::loop_shifted);
  py::class_<H2LmiDesign>(m, "H2LmiDesign",
                          "controller, gamma (Gramian), bound (sqrt(trace W_L)), csdp_status, Q, P, W, eig.")
      .def_readonly("controller", &H2LmiDesign::controller)
      .def_readonly("gamma", &H2LmiDesign::gamma)
      .def_readonly("bound", &H2LmiDesign::bound)
      .def_readonly("csdp_status", &H2LmiDesign::csdp_status)
      .def_readonly("Q", &H2LmiDesign::Q)
      .def_readonly("P", &H2LmiDesign::P)
      .def_readonly("W", &H2LmiDesign::W)
      .def_readonly("eig", &H2LmiDesign::closed_loop_eigenvalues);
  m.def("h2", &h2_py, py::arg("plant") = py::none(), py::arg("Ts") = 0.0, py::arg("method") = "riccati",
        py::arg("form") = py::none(), py::arg("model") = py::none(),
        R"(H2-optimal output feedback for the generalized plant (5.7) (default: the thesis seed plant
(5.81)-(5.83) of `model`, a qball.Parameters, default Table 3.1; model beside plant= is refused). method='riccati': the X and Y Riccati equations (5.59)-(5.60) with cross
terms, observer form x_hat' = A x_hat + B2 u + L (C2 x_hat - y), u = F x_hat; gamma^2 =
tr(B1'X B1) + tr(D12'D12 F Y F') (continuous). Ts > 0 samples a continuous plant by ZOH (w held
too) and designs the discrete controller: form='predictor' (default, strictly proper) or
'current' (u[k] uses y[k], Dk = L0). method='lmi': the LMIs (5.77) solved by CSDP (continuous only),
an H2LmiDesign. Raises NumericalError naming the H2 assumption that fails.)");
  m.def(
      "h2norm",
      [](const py::object& system, const std::optional<StateSpace>& controller) {
        StateSpace s;
        if (controller) s = closed_loop(py::cast<GeneralizedPlant>(system), *controller);
        else
          s = py::isinstance<GeneralizedPlant>(system) ? py::cast<GeneralizedPlant>(system).as_state_space()
                                                       : py::cast<StateSpace>(system);
        return h2_norm(s);
      },
      py::arg("system"), py::arg("controller") = py::none(),
      R"(H2 norm of a StateSpace (or of the closed loop of a GeneralizedPlant with a controller) from the
controllability Gramian: continuous ||G||_2^2 = tr(C W C'), A W + W A' + B B' = 0; discrete
tr(C W C' + D D'), A W A' - W + B B' = 0. inf when unstable or (continuous) D != 0.)");
}

}  // namespace

void add_synthesis(py::module_& m) {
  add_riccati(m);
  add_kalman(m);
  add_h2(m);
}

}  // namespace sdtk::python
