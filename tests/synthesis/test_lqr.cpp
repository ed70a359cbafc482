// lqr / dlqr against the Octave reference, Bryson's rule, and the Kalman gains lqe / dlqe
// (analytic scalar case, the defining formulas and the duality with the regulator).
#include <catch2/catch.hpp>
#include <algorithm>
#include <limits>

#include "sdtk/model/error.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/synthesis/kalman.h"
#include "sdtk/synthesis/lqr.h"
#include "support.h"

using namespace sdtk;
using test::matrix_from_json;
using test::relative_difference;

namespace {

Eigen::MatrixXd sorted_eigenvalues(const Eigen::VectorXcd& eig) {
  std::vector<std::complex<double>> v(eig.data(), eig.data() + eig.size());
  std::sort(v.begin(), v.end(),
            [](auto a, auto b) { return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag(); });
  Eigen::MatrixXd m(v.size(), 2);
  for (std::size_t i = 0; i < v.size(); ++i) m.row(i) << v[i].real(), v[i].imag();
  return m;
}

double max_abs(const Eigen::VectorXcd& eig) { return eig.cwiseAbs().maxCoeff(); }
double max_real(const Eigen::VectorXcd& eig) { return eig.real().maxCoeff(); }

}  // namespace

TEST_CASE("lqr with Q = C'C, R = rho reproduces lqr_rho_1 (1e-9 relative)") {
  const auto ref = test::qball_reference()["lqr_rho_1"];
  const StateSpace x = qball::x_position(qball::Parameters{});
  const LqrWeights w = output_weights(x.C, 1, 1.0);
  const RiccatiSolution s = lqr(x, w);
  CHECK(relative_difference(s.K, matrix_from_json(ref["K"])) < 1e-9);
  CHECK(relative_difference(s.X, matrix_from_json(ref["P"])) < 1e-9);
  CHECK(relative_difference(sorted_eigenvalues(s.closed_loop_eigenvalues), sorted_eigenvalues([&] {
                              const Eigen::MatrixXd e = matrix_from_json(ref["closed_loop_eig_re_im"]);
                              Eigen::VectorXcd v(e.rows());
                              for (Eigen::Index i = 0; i < e.rows(); ++i) v(i) = {e(i, 0), e(i, 1)};
                              return v;
                            }())) < 1e-9);
  // The invariants behind the numbers: K = R^-1 B'X, a small residual, a stable loop.
  CHECK(relative_difference(s.K, w.R.inverse() * x.B.transpose() * s.X) < 1e-12);
  CHECK(s.relative_residual < 1e-12);
  CHECK(max_real(s.closed_loop_eigenvalues) < 0.0);
  CHECK(s.rcond > 0.0);
}

TEST_CASE("a larger rho gives a smaller gain (thesis figure 4.1)") {
  const StateSpace x = qball::x_position(qball::Parameters{});
  const double k1 = lqr(x, output_weights(x.C, 1, 1.0)).K.norm();
  const double k10 = lqr(x, output_weights(x.C, 1, 10.0)).K.norm();
  CHECK(k10 < k1);
}

TEST_CASE("dlqr on the reference ZOH matrices reproduces dlqr_zoh_Ts_0.005 (1e-9 relative)") {
  const auto ref = test::qball_reference();
  const Eigen::MatrixXd Ad = matrix_from_json(ref["zoh_Ts_0.005"]["Ad"]);
  const Eigen::MatrixXd Bd = matrix_from_json(ref["zoh_Ts_0.005"]["Bd"]);
  LqrWeights w{Eigen::MatrixXd::Identity(5, 5), Eigen::MatrixXd::Identity(1, 1), {}};
  const RiccatiSolution s = dlqr(Ad, Bd, w);
  CHECK(relative_difference(s.K, matrix_from_json(ref["dlqr_zoh_Ts_0.005"]["K"])) < 1e-9);
  CHECK(relative_difference(s.X, matrix_from_json(ref["dlqr_zoh_Ts_0.005"]["P"])) < 1e-9);
  const Eigen::MatrixXd K = (w.R + Bd.transpose() * s.X * Bd).inverse() * Bd.transpose() * s.X * Ad;
  CHECK(relative_difference(s.K, K) < 1e-11);
  CHECK(max_abs(s.closed_loop_eigenvalues) < 1.0);
  // lqr(sys, w) dispatches on Ts.
  const StateSpace sys{Ad, Bd, Eigen::MatrixXd::Identity(5, 5), Eigen::MatrixXd::Zero(5, 1), 0.005};
  CHECK(relative_difference(lqr(sys, w).K, s.K) == 0.0);
}

TEST_CASE("Bryson's rule weights by the inverse squared maxima") {
  Eigen::VectorXd xmax(5), umax(1);
  xmax << 0.5, 1.0, 0.2, std::numeric_limits<double>::infinity(), 2.0;
  umax << 0.25;
  const LqrWeights w = bryson_weights(xmax, umax);
  CHECK(w.Q(0, 0) == Approx(4.0));
  CHECK(w.Q(2, 2) == Approx(25.0));
  CHECK(w.Q(3, 3) == 0.0);
  CHECK(w.R(0, 0) == Approx(16.0));
  CHECK((w.Q - Eigen::MatrixXd(w.Q.diagonal().asDiagonal())).norm() == 0.0);
  const RiccatiSolution s = lqr(qball::x_position(qball::Parameters{}), w);
  CHECK(max_real(s.closed_loop_eigenvalues) < 0.0);
  CHECK(s.relative_residual < 1e-12);

  xmax(1) = 0.0;
  CHECK_THROWS_AS(bryson_weights(xmax, umax), InputError);
  xmax(1) = 1.0;
  umax(0) = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH(bryson_weights(xmax, umax), Catch::Contains("u_max[1]"));
  CHECK_THROWS_AS(output_weights(Eigen::MatrixXd::Identity(2, 2), 1, -1.0), InputError);
}

TEST_CASE("lqr with a cross weight N equals lqr of the shifted problem") {
  // u = v - R^-1 N' x turns (Q, R, N) into (Q - N R^-1 N', R, 0) on A - B R^-1 N'.
  const StateSpace x = qball::x_position(qball::Parameters{});
  LqrWeights w = output_weights(x.C, 1, 1.0);
  w.N = Eigen::MatrixXd::Zero(5, 1);
  w.N(0, 0) = 0.3;
  const RiccatiSolution s = lqr(x.A, x.B, w);
  const Eigen::MatrixXd shift = w.R.inverse() * w.N.transpose();
  LqrWeights plain{w.Q - w.N * shift, w.R, {}};
  const RiccatiSolution t = lqr(x.A - x.B * shift, x.B, plain);
  CHECK(relative_difference(s.X, t.X) < 1e-10);
  CHECK(relative_difference(s.K, t.K + shift) < 1e-10);
}

TEST_CASE("lqe matches the analytic scalar Kalman filter") {
  // x' = a x + w, y = x + v: P = r (a + sqrt(a^2 + q / r)), L = P / r.
  const double a = 0.7, q = 2.0, r = 0.5;
  NoiseModel noise{
      Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Constant(1, 1, q), Eigen::MatrixXd::Constant(1, 1, r), {}};
  const KalmanGain k = lqe(Eigen::MatrixXd::Constant(1, 1, a), Eigen::MatrixXd::Ones(1, 1), noise);
  const double P = r * (a + std::sqrt(a * a + q / r));
  CHECK(k.P(0, 0) == Approx(P).epsilon(1e-12));
  CHECK(k.L(0, 0) == Approx(P / r).epsilon(1e-12));
  CHECK(k.estimator_eigenvalues(0).real() == Approx(a - P / r).epsilon(1e-12));
}

TEST_CASE("lqe on the X subsystem: L = (P C' + G Nn) Rn^-1 and a stable estimator") {
  const StateSpace x = qball::x_position(qball::Parameters{});
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(2, 5);
  C(0, 0) = 1.0;
  C(1, 2) = 1.0;
  NoiseModel noise{x.B, Eigen::MatrixXd::Constant(1, 1, 4.0), 1e-4 * Eigen::MatrixXd::Identity(2, 2),
                   Eigen::MatrixXd::Zero(1, 2)};
  noise.Nn(0, 0) = 1e-3;
  const KalmanGain k = lqe(x.A, C, noise);
  const Eigen::MatrixXd L = (k.P * C.transpose() + noise.G * noise.Nn) * noise.Rn.inverse();
  CHECK(relative_difference(k.L, L) < 1e-10);
  CHECK(max_real(k.estimator_eigenvalues) < 0.0);
  CHECK(max_real(Eigen::MatrixXd(x.A - k.L * C).eigenvalues()) < 0.0);
  const Eigen::MatrixXd res = care_residual(x.A.transpose(), C.transpose(), noise.G * noise.Qn * noise.G.transpose(),
                                            noise.Rn, noise.G * noise.Nn, Eigen::MatrixXd::Identity(5, 5), k.P);
  CHECK(res.norm() / k.P.norm() < 1e-10);
  CHECK(k.relative_residual < 1e-12);
}

TEST_CASE("dlqe gives the predictor and current-estimator gains of MATLAB's kalman") {
  const auto ref = test::qball_reference();
  const Eigen::MatrixXd A = matrix_from_json(ref["zoh_Ts_0.005"]["Ad"]);
  const Eigen::MatrixXd B = matrix_from_json(ref["zoh_Ts_0.005"]["Bd"]);
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(2, 5);
  C(0, 0) = 1.0;
  C(1, 2) = 1.0;
  NoiseModel noise{Eigen::MatrixXd::Identity(5, 5),
                   1e-2 * Eigen::MatrixXd::Identity(5, 5),
                   1e-4 * Eigen::MatrixXd::Identity(2, 2),
                   {}};
  const DiscreteKalmanGain k = dlqe(A, C, noise);
  const Eigen::MatrixXd S = C * k.P * C.transpose() + noise.Rn;
  CHECK(relative_difference(k.M, k.P * C.transpose() * S.inverse()) < 1e-10);
  CHECK(relative_difference(k.L, A * k.M) < 1e-10);  // without cross noise L = A M
  CHECK(relative_difference(k.Z, k.P - k.M * S * k.M.transpose()) < 1e-10);
  // The a priori covariance propagates the a posteriori one: P = A Z A' + G Qn G'.
  CHECK(relative_difference(k.P, A * k.Z * A.transpose() + noise.G * noise.Qn * noise.G.transpose()) < 1e-9);
  CHECK(max_abs(k.estimator_eigenvalues) < 1.0);
  CHECK(k.relative_residual < 1e-12);

  noise.Nn = Eigen::MatrixXd::Zero(5, 2);
  noise.Nn(4, 1) = 1e-4;
  const DiscreteKalmanGain c = dlqe(A, C, noise);
  const Eigen::MatrixXd Sc = C * c.P * C.transpose() + noise.Rn;
  CHECK(relative_difference(c.L, (A * c.P * C.transpose() + noise.G * noise.Nn) * Sc.inverse()) < 1e-10);
  CHECK(relative_difference(c.M, c.P * C.transpose() * Sc.inverse()) < 1e-10);
}

TEST_CASE("dlqe with rank-one process noise through the input (G = B)") {
  // Noise on the actuator only, the usual MATLAB dlqe(A, B, C, q, R) use: the DARE is regular
  // (A is invertible, (A, C) detectable), so a gain must come out.
  const auto ref = test::qball_reference();
  const Eigen::MatrixXd A = matrix_from_json(ref["zoh_Ts_0.005"]["Ad"]);
  const Eigen::MatrixXd B = matrix_from_json(ref["zoh_Ts_0.005"]["Bd"]);
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(2, 5);
  C(0, 0) = 1.0;
  C(1, 2) = 1.0;
  NoiseModel noise{B, Eigen::MatrixXd::Constant(1, 1, 4.0), 1e-4 * Eigen::MatrixXd::Identity(2, 2), {}};
  const DiscreteKalmanGain k = dlqe(A, C, noise);
  CHECK(max_abs(k.estimator_eigenvalues) < 1.0);
  CHECK(relative_difference(k.L, A * k.M) < 1e-10);
}

TEST_CASE("Kalman gains reject inconsistent noise models") {
  const StateSpace x = qball::x_position(qball::Parameters{});
  NoiseModel noise{
      Eigen::MatrixXd::Identity(5, 5), Eigen::MatrixXd::Identity(4, 4), Eigen::MatrixXd::Identity(5, 5), {}};
  CHECK_THROWS_WITH(lqe(x.A, x.C, noise), Catch::Contains("Qn"));
  noise.Qn = Eigen::MatrixXd::Identity(5, 5);
  noise.Rn = Eigen::MatrixXd::Identity(2, 2);
  CHECK_THROWS_WITH(dlqe(x.A, x.C, noise), Catch::Contains("Rn"));
}
