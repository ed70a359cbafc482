// Lyapunov equations against their residual and a Kronecker-product solve; H2 norms.
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <random>

#include "sdtk/model/error.h"
#include "sdtk/synthesis/lyapunov.h"
#include "support.h"

using Eigen::MatrixXd;

using sdtk::test::max_real_part;
using sdtk::test::random_matrix;
using sdtk::test::spectral_radius;

namespace {

MatrixXd random_symmetric(std::mt19937& rng, int n) {
  const MatrixXd G = random_matrix(rng, n, n);
  return G + G.transpose();
}

/// Solves sum_k L_k X R_k' = -Q by vec(L X R') = (R kron L) vec(X).
MatrixXd kronecker_solve(const std::vector<std::pair<MatrixXd, MatrixXd>>& terms, const MatrixXd& Q) {
  const int n = static_cast<int>(Q.rows());
  MatrixXd K = MatrixXd::Zero(n * n, n * n);
  for (const auto& [L, R] : terms)
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) K.block(i * n, j * n, n, n) += R(i, j) * L;
  const Eigen::VectorXd x = K.fullPivLu().solve(-Eigen::Map<const Eigen::VectorXd>(Q.data(), n * n));
  return Eigen::Map<const MatrixXd>(x.data(), n, n);
}

}  // namespace

TEST_CASE("lyapunov matches a Kronecker solve and has a small residual", "[lyapunov]") {
  std::mt19937 rng(1);
  for (int n = 1; n <= 8; ++n) {
    const MatrixXd A = random_matrix(rng, n, n) - 3.0 * MatrixXd::Identity(n, n);  // not necessarily stable
    const MatrixXd Q = random_symmetric(rng, n);
    const MatrixXd I = MatrixXd::Identity(n, n);
    const MatrixXd X = sdtk::lyapunov(A, Q);
    const MatrixXd Xk = kronecker_solve({{A, I}, {I, A}}, Q);
    INFO("n = " << n);
    CHECK(sdtk::test::relative_difference(X, Xk) < 1e-10);
    CHECK((A * X + X * A.transpose() + Q).norm() <= 1e-12 * (2 * A.norm() * X.norm() + Q.norm()));
    CHECK((X - X.transpose()).norm() == 0.0);
  }
}

TEST_CASE("discrete_lyapunov matches a Kronecker solve and has a small residual", "[lyapunov]") {
  std::mt19937 rng(2);
  for (int n = 1; n <= 8; ++n) {
    // Complex-pair blocks and eigenvalues on both sides of the unit circle (none with product 1).
    const MatrixXd A = random_matrix(rng, n, n) * (0.9 / std::sqrt(n));
    const MatrixXd Q = random_symmetric(rng, n);
    const MatrixXd I = MatrixXd::Identity(n, n);
    const MatrixXd X = sdtk::discrete_lyapunov(A, Q);
    const MatrixXd Xk = kronecker_solve({{A, A}, {-I, I}}, Q);
    INFO("n = " << n);
    CHECK(sdtk::test::relative_difference(X, Xk) < 1e-10);
    CHECK((A * X * A.transpose() - X + Q).norm() <= 1e-12 * ((A.norm() * A.norm() + 1) * X.norm() + Q.norm()));
  }
}

TEST_CASE("discrete_lyapunov on a 40-state system", "[lyapunov]") {
  std::mt19937 rng(3);
  const int n = 40;
  MatrixXd A = random_matrix(rng, n, n);
  A *= 0.95 / Eigen::EigenSolver<MatrixXd>(A).eigenvalues().cwiseAbs().maxCoeff();  // stable
  const MatrixXd B = random_matrix(rng, n, 3);
  const MatrixXd Q = B * B.transpose();
  const MatrixXd X = sdtk::discrete_lyapunov(A, Q);
  CHECK((A * X * A.transpose() - X + Q).norm() <= 1e-12 * ((A.norm() * A.norm() + 1) * X.norm() + Q.norm()));
  // Q >= 0 and A stable: the Gramian is positive semidefinite.
  CHECK(Eigen::SelfAdjointEigenSolver<MatrixXd>(X).eigenvalues().minCoeff() > -1e-10 * X.norm());
}

TEST_CASE("Lyapunov equations without a unique solution throw", "[lyapunov][failure]") {
  const MatrixXd Q = MatrixXd::Identity(2, 2);
  // lambda = 1 and -1 sum to zero.
  CHECK_THROWS_AS(sdtk::lyapunov((MatrixXd(2, 2) << 1, 0, 0, -1).finished(), Q), sdtk::NumericalError);
  // lambda = +-i (lambda + conj(lambda) = 0).
  CHECK_THROWS_AS(sdtk::lyapunov((MatrixXd(2, 2) << 0, 1, -1, 0).finished(), Q), sdtk::NumericalError);
  // lambda = 2 and 0.5 have product 1.
  CHECK_THROWS_AS(sdtk::discrete_lyapunov((MatrixXd(2, 2) << 2, 1, 0, 0.5).finished(), Q), sdtk::NumericalError);
  // A rotation: lambda conj(lambda) = 1.
  CHECK_THROWS_AS(sdtk::discrete_lyapunov((MatrixXd(2, 2) << 0, 1, -1, 0).finished(), Q), sdtk::NumericalError);
}

TEST_CASE("Lyapunov input errors", "[lyapunov][failure]") {
  CHECK_THROWS_AS(sdtk::lyapunov(MatrixXd::Ones(2, 3), MatrixXd::Identity(2, 2)), sdtk::InputError);
  CHECK_THROWS_AS(sdtk::lyapunov(-MatrixXd::Identity(2, 2), MatrixXd::Identity(3, 3)), sdtk::InputError);
  CHECK_THROWS_AS(sdtk::lyapunov(-MatrixXd::Identity(2, 2), (MatrixXd(2, 2) << 1, 2, 0, 1).finished()),
                  sdtk::InputError);
  MatrixXd A = -MatrixXd::Identity(2, 2);
  A(0, 0) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(sdtk::discrete_lyapunov(A, MatrixXd::Identity(2, 2)), sdtk::InputError);
}

TEST_CASE("h2_norm of first-order systems in closed form", "[lyapunov][h2]") {
  // G(s) = c b / (s + a): ||G||_2^2 = (c b)^2 / (2 a).
  const double a = 3.0, b = 2.0, c = 0.5;
  sdtk::StateSpace g{MatrixXd::Constant(1, 1, -a), MatrixXd::Constant(1, 1, b), MatrixXd::Constant(1, 1, c),
                     MatrixXd::Zero(1, 1), 0.0};
  CHECK(sdtk::h2_norm(g) == Approx(std::sqrt(c * b * c * b / (2 * a))).epsilon(1e-14));
  // x[k+1] = p x + b u, y = c x + d u: ||G||_2^2 = d^2 + (c b)^2 / (1 - p^2).
  const double p = 0.6, d = 0.3;
  sdtk::StateSpace gd{MatrixXd::Constant(1, 1, p), MatrixXd::Constant(1, 1, b), MatrixXd::Constant(1, 1, c),
                      MatrixXd::Constant(1, 1, d), 0.01};
  CHECK(sdtk::h2_norm(gd) == Approx(std::sqrt(d * d + c * b * c * b / (1 - p * p))).epsilon(1e-14));
}

TEST_CASE("h2_norm matches the impulse-response energy of a discrete system", "[lyapunov][h2]") {
  std::mt19937 rng(4);
  const int n = 6;
  sdtk::StateSpace g{random_matrix(rng, n, n) * (0.8 / std::sqrt(n)), random_matrix(rng, n, 2),
                     random_matrix(rng, 3, n), random_matrix(rng, 3, 2), 0.1};
  double energy = g.D.squaredNorm();
  MatrixXd Ak = MatrixXd::Identity(n, n);
  for (int k = 0; k < 2000; ++k) {
    energy += (g.C * Ak * g.B).squaredNorm();
    Ak = g.A * Ak;
  }
  CHECK(sdtk::h2_norm(g) == Approx(std::sqrt(energy)).epsilon(1e-12));
}

TEST_CASE("h2_norm is infinite, with a reason, for unstable or non-strictly-proper systems", "[lyapunov][h2]") {
  std::string reason;
  sdtk::StateSpace unstable{MatrixXd::Constant(1, 1, 0.5), MatrixXd::Ones(1, 1), MatrixXd::Ones(1, 1),
                            MatrixXd::Zero(1, 1), 0.0};
  CHECK(std::isinf(sdtk::h2_norm(unstable, &reason)));
  CHECK_THAT(reason, Catch::Contains("unstable"));
  sdtk::StateSpace feedthrough{MatrixXd::Constant(1, 1, -1.0), MatrixXd::Ones(1, 1), MatrixXd::Ones(1, 1),
                               MatrixXd::Ones(1, 1), 0.0};
  CHECK(std::isinf(sdtk::h2_norm(feedthrough, &reason)));
  CHECK_THAT(reason, Catch::Contains("D != 0"));
  sdtk::StateSpace discrete_unstable{MatrixXd::Constant(1, 1, -1.5), MatrixXd::Ones(1, 1), MatrixXd::Ones(1, 1),
                                     MatrixXd::Zero(1, 1), 0.01};
  CHECK(std::isinf(sdtk::h2_norm(discrete_unstable, &reason)));
  CHECK_THAT(reason, Catch::Contains("magnitude"));
}
