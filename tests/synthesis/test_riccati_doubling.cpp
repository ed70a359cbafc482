// The SDA fast path against the QZ solver (the reference) and the QBall-X4 dlqr reference.
#include <catch2/catch.hpp>
#include <optional>
#include <random>

#include "sdtk/synthesis/riccati_doubling.h"
#include "support.h"

using Eigen::MatrixXd;
using sdtk::RiccatiError;
using sdtk::RiccatiFailure;
using sdtk::test::matrix_from_json;
using sdtk::test::relative_difference;

using sdtk::test::max_real_part;
using sdtk::test::random_matrix;
using sdtk::test::spectral_radius;

namespace {

/// A dense B makes (A, B) controllable almost surely; A has unstable modes; Q = C'C + I, R > 0
/// and a small cross term keep Q - S R^-1 S' > 0.
struct Problem {
  MatrixXd A, B, Q, R, S;
};
Problem random_problem(std::mt19937& rng, int n, int m, bool discrete) {
  Problem p;
  p.A = random_matrix(rng, n, n) / std::sqrt(double(n)) * (discrete ? 1.2 : 1.0);
  if (!discrete) p.A += 0.3 * MatrixXd::Identity(n, n);
  p.B = random_matrix(rng, n, m);
  const MatrixXd C = random_matrix(rng, n, n);
  p.Q = C.transpose() * C + MatrixXd::Identity(n, n);
  const MatrixXd D = random_matrix(rng, m, m);
  p.R = D.transpose() * D + MatrixXd::Identity(m, m);
  p.S = 0.1 * random_matrix(rng, n, m);
  return p;
}

template <class F>
void require_failure(F f, RiccatiFailure expected) {
  try {
    f();
    FAIL("no RiccatiError");
  } catch (const RiccatiError& e) {
    INFO(e.what());
    CHECK(e.failure() == expected);
  }
}

}  // namespace

TEST_CASE("dare_doubling reproduces the QBall-X4 dlqr_zoh_Ts_0.005 (1e-9) and the QZ dare (1e-10)",
          "[riccati_doubling]") {
  const auto ref = sdtk::test::qball_reference();
  const MatrixXd Ad = matrix_from_json(ref["zoh_Ts_0.005"]["Ad"]);
  const MatrixXd Bd = matrix_from_json(ref["zoh_Ts_0.005"]["Bd"]);
  const MatrixXd Q = MatrixXd::Identity(5, 5), R = MatrixXd::Identity(1, 1);
  const sdtk::RiccatiOptions qz_only{.method = sdtk::RiccatiMethod::kSchur};
  const auto qz = sdtk::dare(Ad, Bd, Q, R, MatrixXd(), MatrixXd(), qz_only);
  const auto dyn = sdtk::dare_doubling(Ad, Bd, Q, R);
  const auto fixed = sdtk::dare_doubling_fixed<5, 1>(Eigen::Matrix<double, 5, 5>(Ad), Eigen::Matrix<double, 5, 1>(Bd),
                                                     Eigen::Matrix<double, 5, 5>(Q), Eigen::Matrix<double, 1, 1>(R));
  for (const auto* s : {&dyn, &fixed}) {
    CHECK(relative_difference(s->X, matrix_from_json(ref["dlqr_zoh_Ts_0.005"]["P"])) < 1e-9);
    CHECK(relative_difference(s->K, matrix_from_json(ref["dlqr_zoh_Ts_0.005"]["K"])) < 1e-9);
    CHECK(relative_difference(s->X, qz.X) < 1e-10);
    CHECK(s->relative_residual < 1e-12);
    CHECK(spectral_radius(s->closed_loop_eigenvalues) < 1.0);
    CHECK(s->rcond > 0.0);
  }
}

TEST_CASE("dare_doubling and care_doubling match the QZ solver on random stabilizable problems", "[riccati_doubling]") {
  // The DARE doubling must always succeed. The CARE path goes through a Cayley transform
  // that can cost digits; it must then refuse (so the caller falls back to QZ) rather than
  // return an X with a residual above its 1e-10 acceptance bound.
  std::mt19937 rng(20261214);
  int care_solved = 0;
  for (int trial = 0; trial < 30; ++trial) {
    const int n = 2 + trial % 9, m = 1 + trial % 3;
    for (const bool discrete : {true, false}) {
      const Problem p = random_problem(rng, n, m, discrete);
      INFO("trial " << trial << " n " << n << " m " << m << (discrete ? " DARE" : " CARE"));
      const sdtk::RiccatiOptions qz_only{.method = sdtk::RiccatiMethod::kSchur};
      const auto qz = discrete ? sdtk::dare(p.A, p.B, p.Q, p.R, p.S, MatrixXd(), qz_only)
                               : sdtk::care(p.A, p.B, p.Q, p.R, p.S, MatrixXd(), qz_only);
      std::optional<sdtk::RiccatiSolution> s;
      if (discrete) {
        s = sdtk::dare_doubling(p.A, p.B, p.Q, p.R, p.S);
      } else {
        try {
          s = sdtk::care_doubling(p.A, p.B, p.Q, p.R, p.S);
          ++care_solved;
        } catch (const sdtk::RiccatiError& e) {
          CHECK(e.failure() == sdtk::RiccatiFailure::kNoStabilizingSolution);
          continue;
        }
      }
      CHECK(relative_difference(s->X, qz.X) < (discrete ? 1e-10 : 1e-8));
      CHECK(relative_difference(s->K, qz.K) < (discrete ? 1e-9 : 1e-8));
      CHECK(s->relative_residual < (discrete ? 1e-12 : 1e-10));
      if (discrete) CHECK(spectral_radius(s->closed_loop_eigenvalues) < 1.0);
      else CHECK(max_real_part(s->closed_loop_eigenvalues) < 0.0);
    }
  }
  CHECK(care_solved >= 15);
}

TEST_CASE("fixed-size doubling equals the dynamic-size path", "[riccati_doubling]") {
  std::mt19937 rng(7);
  for (const bool discrete : {true, false}) {
    const Problem p = random_problem(rng, 5, 1, discrete);
    using A5 = Eigen::Matrix<double, 5, 5>;
    using B5 = Eigen::Matrix<double, 5, 1>;
    using R1 = Eigen::Matrix<double, 1, 1>;
    const auto fixed = discrete ? sdtk::dare_doubling_fixed<5, 1>(A5(p.A), B5(p.B), A5(p.Q), R1(p.R), B5(p.S))
                                : sdtk::care_doubling_fixed<5, 1>(A5(p.A), B5(p.B), A5(p.Q), R1(p.R), B5(p.S));
    const auto dyn =
        discrete ? sdtk::dare_doubling(p.A, p.B, p.Q, p.R, p.S) : sdtk::care_doubling(p.A, p.B, p.Q, p.R, p.S);
    CHECK(relative_difference(fixed.X, dyn.X) < 1e-12);
  }
}

TEST_CASE("doubling refuses R not positive definite, bad shapes, asymmetry and NaN", "[riccati_doubling]") {
  const MatrixXd A = MatrixXd::Identity(2, 2) * 1.1, B = MatrixXd::Ones(2, 1), Q = MatrixXd::Identity(2, 2);
  const MatrixXd R_indefinite = -MatrixXd::Identity(1, 1), R_singular = MatrixXd::Zero(1, 1);
  require_failure([&] { sdtk::dare_doubling(A, B, Q, R_singular); }, RiccatiFailure::kRNotPositiveDefinite);
  require_failure([&] { sdtk::care_doubling(A, B, Q, R_indefinite); }, RiccatiFailure::kRNotPositiveDefinite);
  require_failure([&] { sdtk::dare_doubling(A, MatrixXd::Ones(3, 1), Q, MatrixXd::Ones(1, 1)); },
                  RiccatiFailure::kDimensionMismatch);
  MatrixXd Q_asym = Q;
  Q_asym(0, 1) = 0.5;
  require_failure([&] { sdtk::care_doubling(A, B, Q_asym, MatrixXd::Ones(1, 1)); }, RiccatiFailure::kNotSymmetric);
  MatrixXd A_nan = A;
  A_nan(1, 0) = std::nan("");
  require_failure([&] { sdtk::dare_doubling(A_nan, B, Q, MatrixXd::Ones(1, 1)); }, RiccatiFailure::kNonFinite);
}

TEST_CASE("doubling reports an unstabilizable pair or a boundary eigenvalue as an error and not a wrong X",
          "[riccati_doubling]") {
  const MatrixXd Q = MatrixXd::Identity(2, 2), R = MatrixXd::Identity(1, 1);
  // The second state is uncontrollable and unstable (1.5 outside the unit circle, +0.5 right of the axis).
  const MatrixXd B = (MatrixXd(2, 1) << 1, 0).finished();
  require_failure([&] { sdtk::dare_doubling((MatrixXd(2, 2) << 0.5, 0, 0, 1.5).finished(), B, Q, R); },
                  RiccatiFailure::kNoStabilizingSolution);
  require_failure([&] { sdtk::care_doubling((MatrixXd(2, 2) << -1, 0, 0, 0.5).finished(), B, Q, R); },
                  RiccatiFailure::kNoStabilizingSolution);
  // An undamped, unobservable mode on the boundary (z = -1 / s = +-i), controllable: the
  // Riccati solution exists but no stabilizing one does.
  const MatrixXd Q_blind = (MatrixXd(2, 2) << 1, 0, 0, 0).finished();
  const MatrixXd B_both = MatrixXd::Ones(2, 1);
  require_failure([&] { sdtk::dare_doubling((MatrixXd(2, 2) << 0.5, 0, 0, -1).finished(), B_both, Q_blind, R); },
                  RiccatiFailure::kNoStabilizingSolution);
  const MatrixXd Q_osc = (MatrixXd(3, 3) << 1, 0, 0, 0, 0, 0, 0, 0, 0).finished();
  const MatrixXd A_osc = (MatrixXd(3, 3) << -1, 0, 0, 0, 0, 1, 0, -1, 0).finished();
  require_failure([&] { sdtk::care_doubling(A_osc, MatrixXd::Ones(3, 1), Q_osc, R); },
                  RiccatiFailure::kNoStabilizingSolution);
}
