// H2-optimal output feedback: the seed plant against the Octave reference, the Gramian gamma
// against the Riccati formula, optimality under perturbation, cross terms, D22 != 0, the
// discrete predictor form and one failure per thesis assumption.
#include <catch2/catch.hpp>

#include "sdtk/model/qball_x4.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/lyapunov.h"
#include "support.h"

using namespace sdtk;

namespace {

GeneralizedPlant seed() { return qball::h2_seed_plant(qball::Parameters{}); }

// The controller of h2.h for given gains: observer-based (predictor) for an empty L0, the
// current-estimator form otherwise.
StateSpace gain_controller(const GeneralizedPlant& p, const Eigen::MatrixXd& F, const Eigen::MatrixXd& L,
                           const Eigen::MatrixXd& L0 = {}) {
  const Eigen::MatrixXd D = L0.size() ? L0 : Eigen::MatrixXd::Zero(p.controls(), p.measurements());
  return {p.A + p.B2 * F + L * p.C2 - p.B2 * D * p.C2, p.B2 * D - L, F - D * p.C2, D, p.Ts};
}

double gamma_of(const GeneralizedPlant& p, const StateSpace& k) { return h2_norm(closed_loop(p, k)); }

// gamma must not decrease under perturbations of F, L (and L0 in the current form): the design
// is a minimum.
void check_locally_optimal(const GeneralizedPlant& p, const H2Design& d) {
  std::srand(7);
  for (int trial = 0; trial < 4; ++trial) {
    const Eigen::MatrixXd dF = 1e-2 * d.F.norm() * Eigen::MatrixXd::Random(d.F.rows(), d.F.cols());
    const Eigen::MatrixXd dL = 1e-2 * d.L.norm() * Eigen::MatrixXd::Random(d.L.rows(), d.L.cols());
    CHECK(gamma_of(p, gain_controller(p, d.F + dF, d.L, d.L0)) > d.gamma);
    CHECK(gamma_of(p, gain_controller(p, d.F, d.L + dL, d.L0)) > d.gamma);
    if (d.L0.size() == 0) continue;
    const Eigen::MatrixXd dL0 = 1e-2 * d.L0.norm() * Eigen::MatrixXd::Random(d.L0.rows(), d.L0.cols());
    CHECK(gamma_of(p, gain_controller(p, d.F, d.L, d.L0 + dL0)) > d.gamma);
  }
}

void check_assumption(const GeneralizedPlant& p, H2Failure expected, int number) {
  try {
    h2_synthesis(p);
    FAIL("h2_synthesis accepted a plant that violates assumption " << number);
  } catch (const H2AssumptionError& e) {
    CHECK(e.failure() == expected);
    CHECK(assumption_number(e.failure()) == number);
    CHECK_THAT(e.what(), Catch::Contains("assumption " + std::to_string(number)));
  }
}

// The discrete test plant: lightly damped, two measurements, cross terms B1 D21' and D12'C1,
// and D11 != 0.
GeneralizedPlant discrete_test_plant() {
  GeneralizedPlant p;
  p.A.resize(3, 3);
  p.A << 1.0, 0.1, 0.0, -0.05, 0.98, 0.1, 0.0, 0.0, 1.02;
  p.B1.resize(3, 3);
  p.B1 << 0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.05, 0.0, 0.0;
  p.B2.resize(3, 1);
  p.B2 << 0.0, 0.0, 0.1;
  p.C1.resize(2, 3);
  p.C1 << 1.0, 0.0, 0.0, 0.0, 0.0, 0.1;
  p.D11 = Eigen::MatrixXd::Zero(2, 3);
  p.D11(0, 0) = 0.2;
  p.D12.resize(2, 1);
  p.D12 << 0.0, 0.5;
  p.C2.resize(2, 3);
  p.C2 << 1.0, 0.0, 0.0, 0.0, 0.0, 1.0;
  p.D21.resize(2, 3);
  p.D21 << 0.0, 0.1, 0.0, 0.01, 0.0, 0.1;
  p.D22 = Eigen::MatrixXd::Zero(2, 1);
  p.Ts = 0.01;
  return p;
}

// The closed loop with D22 != 0, by substitution: u = (I - Dk D22)^-1 (Ck xk + Dk (C2 x + D21 w)).
StateSpace reference_closed_loop_d22(const GeneralizedPlant& p, const StateSpace& k) {
  const int n = p.states(), nk = k.states();
  const Eigen::MatrixXd Phi =
      (Eigen::MatrixXd::Identity(p.controls(), p.controls()) - k.D * p.D22).partialPivLu().inverse();
  Eigen::MatrixXd Ux(p.controls(), n + nk);  // u = Ux [x; xk] + Uw w
  Ux << Phi * k.D * p.C2, Phi * k.C;
  const Eigen::MatrixXd Uw = Phi * k.D * p.D21;
  Eigen::MatrixXd Yx(p.measurements(), n + nk);  // y = Yx [x; xk] + Yw w
  Yx << p.C2, Eigen::MatrixXd::Zero(p.measurements(), nk);
  Yx += p.D22 * Ux;
  const Eigen::MatrixXd Yw = p.D21 + p.D22 * Uw;
  StateSpace cl;
  cl.A.resize(n + nk, n + nk);
  cl.A << p.A, Eigen::MatrixXd::Zero(n, nk), Eigen::MatrixXd::Zero(nk, n), k.A;
  cl.A.topRows(n) += p.B2 * Ux;
  cl.A.bottomRows(nk) += k.B * Yx;
  cl.B.resize(n + nk, p.disturbances());
  cl.B << p.B1 + p.B2 * Uw, k.B * Yw;
  cl.C.resize(p.performance_outputs(), n + nk);
  cl.C << p.C1, Eigen::MatrixXd::Zero(p.performance_outputs(), nk);
  cl.C += p.D12 * Ux;
  cl.D = p.D11 + p.D12 * Uw;
  cl.Ts = p.Ts;
  return cl;
}

}  // namespace

TEST_CASE("H2 on the seed plant reproduces gamma = 0.0244931067698 (1e-9 relative)") {
  const double ref = test::qball_reference()["h2_seed_plant"]["gamma"].get<double>();
  const GeneralizedPlant p = seed();
  const H2Design d = h2_synthesis(p);
  CHECK(std::abs(d.gamma - ref) / ref < 1e-9);
  CHECK(std::abs(d.gamma_riccati - ref) / ref < 1e-9);
  CHECK(d.closed_loop_eigenvalues.size() == 12);
  CHECK(d.closed_loop_eigenvalues.real().maxCoeff() < 0.0);
  CHECK_FALSE(d.loop_shifted);
  CHECK(d.x.relative_residual < 1e-10);
  CHECK(d.y.relative_residual < 1e-10);
  // Realization of h2.h: Bk = -L, Ck = F, Dk = 0, and the thesis sign of L and F.
  CHECK(test::relative_difference(d.controller.B, -d.L) == 0.0);
  CHECK(test::relative_difference(d.controller.C, d.F) == 0.0);
  CHECK(d.controller.D.isZero(0.0));
  const Eigen::MatrixXd R1 = p.D12.transpose() * p.D12;
  CHECK(test::relative_difference(d.F, -R1.inverse() * p.B2.transpose() * d.x.X) < 1e-12);
  const Eigen::MatrixXd R2 = p.D21 * p.D21.transpose();
  CHECK(test::relative_difference(d.L, -d.y.X * p.C2.transpose() * R2.inverse()) < 1e-12);
}

TEST_CASE("the Gramian gamma equals the Riccati formula and its dual") {
  const GeneralizedPlant p = seed();
  const H2Design d = h2_synthesis(p);
  CHECK(std::abs(d.gamma - d.gamma_riccati) / d.gamma < 1e-9);
  // Dual form of the same completion of squares: tr(C1 Y C1') + tr(L R2 L' X).
  const Eigen::MatrixXd R2 = p.D21 * p.D21.transpose();
  const double dual2 = (p.C1 * d.y.X * p.C1.transpose()).trace() + (d.L * R2 * d.L.transpose() * d.x.X).trace();
  CHECK(std::abs(std::sqrt(dual2) - d.gamma) / d.gamma < 1e-9);
  // The thesis realization (5.57) (state -x_hat) has the same closed-loop norm.
  const StateSpace flipped{d.controller.A, -d.controller.B, -d.controller.C, d.controller.D, 0.0};
  CHECK(std::abs(gamma_of(p, flipped) - d.gamma) / d.gamma < 1e-12);
  check_locally_optimal(p, d);
}

TEST_CASE("cross terms D12'C1 and B1 D21' are handled, not refused") {
  GeneralizedPlant p = seed();
  p.C1(1, 0) = 0.004;   // D12'C1 != 0
  p.D21(0, 0) = 0.002;  // B1 D21' != 0
  REQUIRE((p.D12.transpose() * p.C1).norm() > 0.0);
  REQUIRE((p.B1 * p.D21.transpose()).norm() > 0.0);
  const H2Design d = h2_synthesis(p);
  CHECK(d.closed_loop_eigenvalues.real().maxCoeff() < 0.0);
  CHECK(std::abs(d.gamma - d.gamma_riccati) / d.gamma < 1e-9);
  check_locally_optimal(p, d);
}

TEST_CASE("D22 != 0 is handled by the loop shift") {
  GeneralizedPlant p = seed();
  const H2Design plain = h2_synthesis(p);
  p.D22(0, 0) = 0.05;
  const H2Design d = h2_synthesis(p);
  CHECK(d.loop_shifted);
  CHECK(std::abs(d.gamma - plain.gamma) / plain.gamma < 1e-12);
  // Close the loop with D22 by hand: y = C2 x + D21 w + D22 Ck xk (Dk = 0).
  const StateSpace& k = d.controller;
  const int n = p.states(), nk = k.states();
  StateSpace cl;
  cl.A.resize(n + nk, n + nk);
  cl.A << p.A, p.B2 * k.C, k.B * p.C2, k.A + k.B * p.D22 * k.C;
  cl.B.resize(n + nk, p.disturbances());
  cl.B << p.B1, k.B * p.D21;
  cl.C.resize(p.performance_outputs(), n + nk);
  cl.C << p.C1, p.D12 * k.C;
  cl.D = p.D11;
  CHECK(std::abs(h2_norm(cl) - d.gamma) / d.gamma < 1e-9);
}

TEST_CASE("discrete H2 (predictor form): Gramian gamma, Riccati formula with D11, optimality") {
  const GeneralizedPlant p = discrete_test_plant();
  const H2Design d = h2_synthesis(p);
  CHECK(d.controller.Ts == 0.01);
  CHECK(d.closed_loop_eigenvalues.cwiseAbs().maxCoeff() < 1.0);
  CHECK(std::abs(d.gamma - d.gamma_riccati) / d.gamma < 1e-9);
  check_locally_optimal(p, d);
}

TEST_CASE("discrete H2 (current-estimator form): smaller gamma, Gramian = formula, optimal feedthrough") {
  const GeneralizedPlant p = discrete_test_plant();
  const H2Design predictor = h2_synthesis(p);
  const H2Design d = h2_synthesis(p, DiscreteH2Form::kCurrent);
  REQUIRE(d.L0.rows() == p.controls());
  CHECK((d.controller.D - d.L0).norm() == 0.0);
  CHECK(d.L0.norm() > 0.0);
  CHECK(d.closed_loop_eigenvalues.cwiseAbs().maxCoeff() < 1.0);
  // The formula about the full-information law and the closed-loop Gramian, two routes.
  CHECK(std::abs(d.gamma - d.gamma_riccati) / d.gamma < 1e-9);
  // Using y[k] in u[k] can only help; here it does by a margin.
  CHECK(d.gamma < predictor.gamma * (1.0 - 1e-3));
  // The same X, Y, F and L as the predictor form: only the feedthrough is new.
  CHECK((d.F - predictor.F).norm() == 0.0);
  CHECK((d.L - predictor.L).norm() == 0.0);
  check_locally_optimal(p, d);
  // Continuous time ignores the form.
  const H2Design c = h2_synthesis(seed(), DiscreteH2Form::kCurrent);
  CHECK(c.L0.size() == 0);
  CHECK(c.controller.D.norm() == 0.0);
}

TEST_CASE("discrete H2 (current form) with D22 != 0: the loop shift keeps gamma") {
  GeneralizedPlant p = discrete_test_plant();
  const H2Design plain = h2_synthesis(p, DiscreteH2Form::kCurrent);
  p.D22 << 0.05, -0.02;
  const H2Design d = h2_synthesis(p, DiscreteH2Form::kCurrent);
  CHECK(d.loop_shifted);
  CHECK(std::abs(d.gamma - plain.gamma) / plain.gamma < 1e-12);
  CHECK(std::abs(h2_norm(reference_closed_loop_d22(p, d.controller)) - d.gamma) / d.gamma < 1e-9);
  // The library's loop shift (h2.h, used by h2norm --controller) against the test's own.
  CHECK(std::abs(h2_norm(sdtk::closed_loop_with_d22(p, d.controller)) - d.gamma) / d.gamma < 1e-9);
}

TEST_CASE("each failed H2 assumption is named") {
  SECTION("1: D11 != 0 in continuous time") {
    GeneralizedPlant p = seed();
    p.D11(0, 0) = 1.0;
    check_assumption(p, H2Failure::kD11NonZero, 1);
  }
  SECTION("3: an unstable wind filter is not stabilizable through u") {
    GeneralizedPlant p = seed();
    p.A(5, 5) = 0.2;
    check_assumption(p, H2Failure::kNotStabilizable, 3);
  }
  SECTION("3: no position or angle measurement is not detectable") {
    GeneralizedPlant p = seed();
    p.C2.setZero();
    check_assumption(p, H2Failure::kNotDetectable, 3);
  }
  SECTION("4: D12 = 0 (no control weight)") {
    GeneralizedPlant p = seed();
    p.D12.setZero();
    check_assumption(p, H2Failure::kD12RankDeficient, 4);
  }
  SECTION("4: D21 = 0 (no measurement noise)") {
    GeneralizedPlant p = seed();
    p.D21.setZero();
    check_assumption(p, H2Failure::kD21RankDeficient, 4);
  }
  SECTION("5: C1 = 0 leaves the integrators as control zeros at s = 0") {
    GeneralizedPlant p = seed();
    p.C1.setZero();
    check_assumption(p, H2Failure::kControlZeroOnBoundary, 5);
  }
  SECTION("5: B1 = 0 leaves the integrators as sensor zeros at s = 0") {
    GeneralizedPlant p = seed();
    p.B1.setZero();
    check_assumption(p, H2Failure::kSensorZeroOnBoundary, 5);
  }
  SECTION("discrete: a unit-circle zero is named as assumption 5") {
    GeneralizedPlant p = seed();
    p.A = Eigen::MatrixXd::Identity(6, 6) + 0.001 * p.A;  // not a ZOH, just a discrete plant
    p.Ts = 0.001;
    p.B1.setZero();
    check_assumption(p, H2Failure::kSensorZeroOnBoundary, 5);
  }
}

TEST_CASE("D11 != 0 is allowed in discrete time") {
  GeneralizedPlant p = seed();
  p.A = Eigen::MatrixXd::Identity(6, 6) + 0.001 * p.A;
  p.B1 *= std::sqrt(0.001);
  p.B2 *= 0.001;
  p.Ts = 0.001;
  p.D11(0, 0) = 0.1;
  const H2Design d = h2_synthesis(p);
  CHECK(std::abs(d.gamma - d.gamma_riccati) / d.gamma < 1e-9);
  CHECK(d.gamma > 0.1);
}
