// Van Loan's sampled cost and noise covariance against composite Simpson integration of
// their defining integrals (1e-10 relative with 2000 panels), lqrd against the
// transformed problem without cross term and against perturbed gains, kalmd, discrete
// H2 on the sampled generalized plant, and controller emulation.
#include <catch2/catch.hpp>

#include "discretize_plants.h"
#include "sdtk/discretize/c2d.h"
#include "sdtk/discretize/lqrd.h"
#include "sdtk/discretize/matrix_functions.h"
#include "sdtk/discretize/van_loan.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/synthesis/lyapunov.h"
#include "support.h"

using namespace sdtk;
using Eigen::MatrixXd;

namespace {

/// Composite Simpson's rule of f over [0, T] with `panels` (even) subintervals.
MatrixXd simpson(const std::function<MatrixXd(double)>& f, double T, int panels = 2000) {
  const double h = T / panels;
  MatrixXd sum = f(0.0) + f(T);
  for (int i = 1; i < panels; ++i) sum += (i % 2 ? 4.0 : 2.0) * f(i * h);
  return sum * h / 3.0;
}

/// The sampled-data cost sum_k [x;u]' W_d [x;u] of u[k] = -K x[k] from x0, by the
/// discrete Lyapunov equation of the closed loop (infinite when it is unstable).
double sampled_cost(const SampledCost& s, const MatrixXd& K, const Eigen::VectorXd& x0) {
  const MatrixXd Acl = s.Ad - s.Bd * K;
  if (Eigen::EigenSolver<MatrixXd>(Acl, false).eigenvalues().cwiseAbs().maxCoeff() >= 1.0)
    return std::numeric_limits<double>::infinity();
  const MatrixXd W = s.Qd - s.Nd * K - K.transpose() * s.Nd.transpose() + K.transpose() * s.Rd * K;
  return x0.dot(discrete_lyapunov(Acl.transpose(), W) * x0);
}

StateSpace qball_x() { return qball::x_position(qball::Parameters{}); }

}  // namespace

TEST_CASE("Van Loan Qd, Rd, Nd equal the integral of the continuous cost over one sample") {
  const auto plant = qball_x();
  const int n = 5;
  Eigen::MatrixXd Q = MatrixXd::Identity(n, n), R = MatrixXd::Constant(1, 1, 0.5), N = MatrixXd::Zero(n, 1);
  Q(0, 1) = Q(1, 0) = 0.2;
  N(2, 0) = 0.05;
  for (double T : test::test_periods()) {
    INFO("Ts = " << T);
    const auto s = van_loan_cost(plant.A, plant.B, Q, R, N, T);
    // [x(t); u] = e^{F t} [x0; u0] with F = [[A B],[0 0]]: integrand e^{F't} W e^{Ft}.
    MatrixXd F = MatrixXd::Zero(n + 1, n + 1), W(n + 1, n + 1);
    F.topLeftCorner(n, n) = plant.A;
    F.topRightCorner(n, 1) = plant.B;
    W << Q, N, N.transpose(), R;
    const MatrixXd I = simpson(
        [&](double t) {
          const MatrixXd E = matrix_exponential(F * t);
          return MatrixXd(E.transpose() * W * E);
        },
        T);
    CHECK(test::relative_difference(s.Qd, I.topLeftCorner(n, n)) < 1e-10);
    CHECK(test::relative_difference(s.Nd, I.topRightCorner(n, 1)) < 1e-10);
    CHECK(test::relative_difference(s.Rd, I.bottomRightCorner(1, 1)) < 1e-10);
    const auto zoh = zoh_matrices(plant.A, plant.B, T);
    CHECK(test::relative_difference(s.Ad, zoh.Ad) < 1e-12);
    CHECK(test::relative_difference(s.Bd, zoh.Bd) < 1e-12);
    CHECK((s.Qd - s.Qd.transpose()).norm() == 0.0);
  }
}

TEST_CASE("Van Loan process noise covariance equals its integral, and kalmd uses Rn / Ts") {
  const auto stiff = test::discretize_plants()[3].sys;
  const auto plant = qball_x();
  for (const auto& A : {plant.A, stiff.A}) {
    const auto n = A.rows();
    const MatrixXd G = MatrixXd::Identity(n, n), Qn = MatrixXd::Identity(n, n) * 0.3;
    for (double T : {0.001, 0.02}) {
      const auto s = van_loan_noise(A, G, Qn, T);
      const MatrixXd I = simpson(
          [&](double t) {
            const MatrixXd E = matrix_exponential(A * t);
            return MatrixXd(E * G * Qn * G.transpose() * E.transpose());
          },
          T, n == 2 ? 20000 : 2000);  // the stiff mode decays in 1e-4 s: a finer grid
      CHECK(test::relative_difference(s.Qd, I) < 1e-10);
      CHECK(test::relative_difference(s.Ad, matrix_exponential(A * T)) < 1e-12);
    }
  }
  // kalmd on the X subsystem measuring X and theta, with the thesis' wind noise weights.
  MatrixXd C = MatrixXd::Zero(2, 5);
  C(0, 0) = C(1, 2) = 1.0;
  const qball::H2Weights hw;
  const NoiseModel noise{hw.W1, MatrixXd::Identity(1, 1), MatrixXd::Identity(2, 2) * 1e-4, {}};
  const double T = 0.01;
  const auto k = kalmd(plant.A, C, noise, T);
  CHECK(test::relative_difference(k.Rd, noise.Rn / T) == 0.0);
  CHECK(test::relative_difference(k.Qd, van_loan_noise(plant.A, hw.W1, noise.Qn, T).Qd) == 0.0);
  CHECK(k.gain.estimator_eigenvalues.cwiseAbs().maxCoeff() < 1.0);
  CHECK(k.gain.relative_residual < 1e-12);
  // The predictor gain is A times the innovation gain (no cross term).
  CHECK(test::relative_difference(k.gain.L, k.Ad * k.gain.M) < 1e-10);
  CHECK_THROWS_AS(
      kalmd(plant.A, C, {hw.W1, MatrixXd::Identity(1, 1), MatrixXd::Identity(2, 2), MatrixXd::Ones(1, 2)}, T),
      InputError);
}

TEST_CASE("lqrd equals dlqr of the transformed problem without cross term, and is optimal") {
  const auto plant = qball_x();
  const LqrWeights w = output_weights(plant.C, 1, 1.0);
  for (double T : test::test_periods()) {
    INFO("Ts = " << T);
    const auto d = lqrd(plant.A, plant.B, w, T);
    const auto& s = d.sampled;
    CHECK(d.riccati.relative_residual < 1e-12);
    CHECK(d.riccati.closed_loop_eigenvalues.cwiseAbs().maxCoeff() < 1.0);
    // u = v - Rd^-1 Nd' x removes the cross term: At = Ad - Bd Rd^-1 Nd', Qt = Qd - Nd Rd^-1 Nd'.
    const MatrixXd RinvNt = s.Rd.ldlt().solve(s.Nd.transpose());
    const auto t = dlqr(s.Ad - s.Bd * RinvNt, s.Bd, {s.Qd - s.Nd * RinvNt, s.Rd, {}});
    CHECK(test::relative_difference(d.riccati.K, t.K + RinvNt) < 1e-9);
    CHECK(test::relative_difference(d.riccati.X, t.X) < 1e-9);
    // The optimum: x0' X x0 is the sampled-data cost of K, and perturbed gains cost more.
    Eigen::VectorXd x0(5);
    x0 << 0.5, 0, 0, 0, 0;
    const double best = sampled_cost(s, d.riccati.K, x0);
    CHECK(std::abs(best - x0.dot(d.riccati.X * x0)) < 1e-9 * best);
    for (int i = 0; i < 5; ++i)
      for (double delta : {-0.01, 0.01}) {
        MatrixXd K = d.riccati.K;
        K(0, i) *= 1.0 + delta;
        CHECK(sampled_cost(s, K, x0) > best);
      }
    // As Ts -> 0 the cost approaches the continuous optimum x0' P x0 from above.
    const auto c = lqr(plant.A, plant.B, w);
    CHECK(best >= x0.dot(c.X * x0) * (1.0 - 1e-12));
  }
  // At Ts = 5 ms the lqrd gain is close to the continuous one (the thesis' design).
  const auto ref = test::qball_reference();
  CHECK(test::relative_difference(lqrd(plant.A, plant.B, w, 1e-4).riccati.K,
                                  test::matrix_from_json(ref["lqr_rho_1"]["K"])) < 1e-2);
}

TEST_CASE("dlqr on the ZOH plant matches the reference at Ts = 5 ms") {
  const auto ref = test::qball_reference()["dlqr_zoh_Ts_0.005"];
  const auto plant = qball_x();
  const auto d = dlqr_zoh(plant.A, plant.B, {MatrixXd::Identity(5, 5), MatrixXd::Identity(1, 1), {}}, 0.005);
  CHECK(test::relative_difference(d.K, test::matrix_from_json(ref["K"])) < 1e-9);
  CHECK(test::relative_difference(d.X, test::matrix_from_json(ref["P"])) < 1e-9);
}

TEST_CASE("discrete H2 on the sampled seed plant stabilizes it, with consistent norms") {
  const auto plant = qball::h2_seed_plant(qball::Parameters{});
  for (double T : {0.02, 0.005, 0.001}) {
    INFO("Ts = " << T);
    const auto d = discrete_h2(plant, T);
    CHECK(d.controller.Ts == T);
    const auto loop = closed_loop(zoh_generalized_plant(plant, T), d.controller);
    CHECK(poles(loop).cwiseAbs().maxCoeff() < 1.0);
    CHECK(std::abs(d.gamma - d.gamma_riccati) < 1e-8 * d.gamma);
    CHECK(std::abs(h2_norm(loop) - d.gamma) < 1e-9 * d.gamma);
  }
}

TEST_CASE("emulation: static gains pass unchanged, the H2 controller stays stabilizing at 500 Hz") {
  const StateSpace gain{MatrixXd::Zero(0, 0), MatrixXd::Zero(0, 5), MatrixXd::Zero(1, 0), -MatrixXd::Ones(1, 5)};
  for (const auto m : all_c2d_methods()) {
    const auto d = discretize_controller(gain, 0.002, m, {10.0});
    CHECK(d.D == gain.D);
    CHECK(d.states() == 0);
    CHECK(d.Ts == 0.002);
  }
  const auto plant = qball::h2_seed_plant(qball::Parameters{});
  const auto h2 = h2_synthesis(plant);
  const ControllerFile file{h2.controller, {{"design", "h2"}}};
  const auto sampled = zoh_generalized_plant(plant, 0.002);
  for (const auto m : {C2dMethod::kZoh, C2dMethod::kTustin, C2dMethod::kPrewarp, C2dMethod::kMatched}) {
    INFO(to_string(m));
    if (m == C2dMethod::kMatched) {
      CHECK_THROWS_AS(discretize_controller_file(file, 0.002, m, {}), InputError);  // MIMO controller
      continue;
    }
    const auto d = discretize_controller_file(file, 0.002, m, {20.0});
    CHECK(d.provenance.at("design") == "h2");
    CHECK(d.provenance.at("discretized_by") == to_string(m));
    CHECK(d.controller.Ts == 0.002);
    CHECK(poles(closed_loop(sampled, d.controller)).cwiseAbs().maxCoeff() < 1.0);
  }
  CHECK_THROWS_AS(discretize_controller_file({c2d(h2.controller, 0.002, C2dMethod::kZoh), {}}, 0.002, C2dMethod::kZoh),
                  InputError);
}
