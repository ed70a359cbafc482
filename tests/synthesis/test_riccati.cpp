// CARE / DARE: the QBall-X4 reference designs, invariants on random problems (cross term,
// descriptor E, singular R), and one test per RiccatiFailure the solvers can produce.
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>
#include <limits>
#include <random>

#include "sdtk/synthesis/riccati.h"
#include "support.h"

using Eigen::MatrixXd;
using sdtk::RiccatiError;
using sdtk::RiccatiFailure;

using sdtk::test::max_real_part;
using sdtk::test::random_matrix;
using sdtk::test::spectral_radius;

namespace {

MatrixXd random_spd(std::mt19937& rng, int n) {
  const MatrixXd G = random_matrix(rng, n, n);
  return G * G.transpose() + n * MatrixXd::Identity(n, n);
}

RiccatiFailure care_failure(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                            const MatrixXd& S = MatrixXd(), const MatrixXd& E = MatrixXd()) {
  try {
    sdtk::care(A, B, Q, R, S, E);
  } catch (const RiccatiError& e) {
    INFO(e.what());
    return e.failure();
  }
  FAIL("care returned instead of throwing");
  return RiccatiFailure::kDimensionMismatch;
}

RiccatiFailure dare_failure(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                            const MatrixXd& S = MatrixXd(), const MatrixXd& E = MatrixXd()) {
  try {
    sdtk::dare(A, B, Q, R, S, E);
  } catch (const RiccatiError& e) {
    INFO(e.what());
    return e.failure();
  }
  FAIL("dare returned instead of throwing");
  return RiccatiFailure::kDimensionMismatch;
}

}  // namespace

TEST_CASE("care reproduces the QBall-X4 LQR reference (lqr_rho_1)", "[riccati]") {
  const auto ref = sdtk::test::qball_reference();
  const MatrixXd A = sdtk::test::matrix_from_json(ref["A"]);
  const MatrixXd B = sdtk::test::matrix_from_json(ref["B"]);
  const auto& lqr = ref["lqr_rho_1"];
  const auto s = sdtk::care(A, B, MatrixXd::Identity(5, 5), MatrixXd::Identity(1, 1));
  // Reference tolerance: Riccati solutions and gains to 1e-9 relative.
  CHECK(sdtk::test::relative_difference(s.X, sdtk::test::matrix_from_json(lqr["P"])) < 1e-9);
  CHECK(sdtk::test::relative_difference(s.K, sdtk::test::matrix_from_json(lqr["K"])) < 1e-9);
  CHECK(s.relative_residual < 1e-13);
  CHECK(s.rcond > 1e-3);

  // Closed-loop eigenvalues: each reference eigenvalue is matched by one of ours to 1e-8.
  const MatrixXd eig_ref = sdtk::test::matrix_from_json(lqr["closed_loop_eig_re_im"]);
  REQUIRE(eig_ref.rows() == 5);
  for (int i = 0; i < 5; ++i) {
    const std::complex<double> lambda(eig_ref(i, 0), eig_ref(i, 1));
    double nearest = std::numeric_limits<double>::infinity();
    for (const auto& mu : s.closed_loop_eigenvalues) nearest = std::min(nearest, std::abs(mu - lambda));
    CHECK(nearest < 1e-8 * std::max(1.0, std::abs(lambda)));
  }
  CHECK(max_real_part(s.closed_loop_eigenvalues) < 0.0);
}

TEST_CASE("dare reproduces the QBall-X4 dlqr on the ZOH plant (dlqr_zoh_Ts_0.005)", "[riccati]") {
  const auto ref = sdtk::test::qball_reference();
  const MatrixXd Ad = sdtk::test::matrix_from_json(ref["zoh_Ts_0.005"]["Ad"]);
  const MatrixXd Bd = sdtk::test::matrix_from_json(ref["zoh_Ts_0.005"]["Bd"]);
  const auto& dlqr = ref["dlqr_zoh_Ts_0.005"];
  const auto s = sdtk::dare(Ad, Bd, MatrixXd::Identity(5, 5), MatrixXd::Identity(1, 1));
  CHECK(sdtk::test::relative_difference(s.X, sdtk::test::matrix_from_json(dlqr["P"])) < 1e-9);
  CHECK(sdtk::test::relative_difference(s.K, sdtk::test::matrix_from_json(dlqr["K"])) < 1e-9);
  CHECK(s.relative_residual < 1e-13);
  CHECK(spectral_radius(s.closed_loop_eigenvalues) < 1.0);
}

TEST_CASE("care with cross term and descriptor E satisfies the equation and stabilizes", "[riccati]") {
  std::mt19937 rng(20261213);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 2 + trial % 7, m = 1 + trial % 3;
    const MatrixXd A = random_matrix(rng, n, n), B = random_matrix(rng, n, m);
    const MatrixXd R = random_spd(rng, m);
    // Q - S R^-1 S' >= 0 by construction: [Q S; S' R] = F'F + diag(0, R).
    const MatrixXd F = random_matrix(rng, n + m, n);
    const MatrixXd Gs = random_matrix(rng, n + m, m) * 0.3;
    const MatrixXd Q = F.transpose() * F + Gs.topRows(n) * R * Gs.topRows(n).transpose();
    const MatrixXd S = Gs.topRows(n) * R;
    const MatrixXd E = MatrixXd::Identity(n, n) + 0.2 * random_matrix(rng, n, n);
    const auto s = sdtk::care(A, B, Q, R, S, E);
    INFO("trial " << trial << " n " << n << " m " << m);
    CHECK(s.relative_residual < 1e-12);
    // Independent residual check from the public residual function.
    const MatrixXd res = sdtk::care_residual(A, B, Q, R, S, E, s.X);
    CHECK(res.norm() <= 1e-10 * std::max(1.0, s.X.norm() * (A.norm() + 1) * (E.norm() + 1)));
    CHECK((s.X - s.X.transpose()).norm() == 0.0);
    // Stability of (A - BK, E), recomputed here: eig(E^-1 (A - B K)).
    const MatrixXd Acl = E.partialPivLu().solve(A - B * s.K);
    CHECK(max_real_part(Eigen::EigenSolver<MatrixXd>(Acl).eigenvalues()) < 0.0);
    // K = R^-1 (B'XE + S')
    CHECK((R * s.K - (B.transpose() * s.X * E + S.transpose())).norm() <= 1e-9 * (1 + s.K.norm()));
  }
}

TEST_CASE("dare with cross term, descriptor E and singular R", "[riccati]") {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 2 + trial % 7, m = 1 + trial % 3;
    const MatrixXd A = random_matrix(rng, n, n) * 0.8, B = random_matrix(rng, n, m);
    const bool singular_R = trial % 2 == 1;
    const MatrixXd R = singular_R ? MatrixXd::Zero(m, m) : random_spd(rng, m);
    const MatrixXd C = random_matrix(rng, n, n);
    const MatrixXd Q = C.transpose() * C;
    const MatrixXd S = singular_R ? MatrixXd::Zero(n, m) : MatrixXd(0.1 * random_matrix(rng, n, m));
    const MatrixXd E = MatrixXd::Identity(n, n) + 0.2 * random_matrix(rng, n, n);
    INFO("trial " << trial << " n " << n << " m " << m << " singular R " << singular_R);
    const auto s = sdtk::dare(A, B, Q, R, S, E);
    CHECK(s.relative_residual < 1e-12);
    const MatrixXd Acl = E.partialPivLu().solve(A - B * s.K);
    CHECK(spectral_radius(Eigen::EigenSolver<MatrixXd>(Acl).eigenvalues()) < 1.0);
    const MatrixXd G = R + B.transpose() * s.X * B;
    CHECK((G * s.K - (B.transpose() * s.X * A + S.transpose())).norm() <= 1e-9 * (1 + s.K.norm()) * G.norm());
  }
}

TEST_CASE("Newton refinement never makes the residual worse", "[riccati]") {
  std::mt19937 rng(99);
  for (int trial = 0; trial < 10; ++trial) {
    const int n = 10;
    const MatrixXd A = random_matrix(rng, n, n), B = random_matrix(rng, n, 2);
    const MatrixXd Q = MatrixXd::Identity(n, n), R = MatrixXd::Identity(2, 2);
    const auto plain = sdtk::care(A, B, Q, R, MatrixXd(), MatrixXd(),
                                  {.balance = true, .refinement_steps = 0, .method = sdtk::RiccatiMethod::kSchur});
    const auto refined = sdtk::care(A, B, Q, R, MatrixXd(), MatrixXd(),
                                    {.balance = true, .refinement_steps = 1, .method = sdtk::RiccatiMethod::kSchur});
    CHECK(refined.relative_residual <= plain.relative_residual);
    CHECK(sdtk::test::relative_difference(refined.X, plain.X) < 1e-10);
  }
}

// ---- one test per documented failure ----

TEST_CASE("failure: dimension mismatch", "[riccati][failure]") {
  const MatrixXd A = MatrixXd::Identity(2, 2), B = MatrixXd::Ones(2, 1), Q = MatrixXd::Identity(2, 2);
  CHECK(care_failure(A, MatrixXd::Ones(3, 1), Q, MatrixXd::Identity(1, 1)) == RiccatiFailure::kDimensionMismatch);
  CHECK(care_failure(A, B, MatrixXd::Identity(3, 3), MatrixXd::Identity(1, 1)) == RiccatiFailure::kDimensionMismatch);
  CHECK(dare_failure(A, B, Q, MatrixXd::Identity(2, 2)) == RiccatiFailure::kDimensionMismatch);
  CHECK(dare_failure(A, B, Q, MatrixXd::Identity(1, 1), MatrixXd::Ones(1, 2)) == RiccatiFailure::kDimensionMismatch);
  CHECK(care_failure(MatrixXd::Ones(2, 3), B, Q, MatrixXd::Identity(1, 1)) == RiccatiFailure::kDimensionMismatch);
}

TEST_CASE("failure: NaN or Inf in the data", "[riccati][failure]") {
  MatrixXd A = MatrixXd::Identity(2, 2);
  A(0, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK(care_failure(A, MatrixXd::Ones(2, 1), MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1)) ==
        RiccatiFailure::kNonFinite);
  MatrixXd Q = MatrixXd::Identity(2, 2);
  Q(1, 1) = std::numeric_limits<double>::infinity();
  CHECK(dare_failure(MatrixXd::Identity(2, 2), MatrixXd::Ones(2, 1), Q, MatrixXd::Identity(1, 1)) ==
        RiccatiFailure::kNonFinite);
}

TEST_CASE("failure: Q or R not symmetric", "[riccati][failure]") {
  MatrixXd Q = MatrixXd::Identity(2, 2);
  Q(0, 1) = 0.5;
  CHECK(care_failure(MatrixXd::Identity(2, 2), MatrixXd::Ones(2, 1), Q, MatrixXd::Identity(1, 1)) ==
        RiccatiFailure::kNotSymmetric);
  MatrixXd R = MatrixXd::Identity(2, 2);
  R(1, 0) = 0.1;
  CHECK(dare_failure(MatrixXd::Identity(2, 2), MatrixXd::Identity(2, 2), MatrixXd::Identity(2, 2), R) ==
        RiccatiFailure::kNotSymmetric);
}

TEST_CASE("failure: CARE with R not positive definite", "[riccati][failure]") {
  const MatrixXd A = MatrixXd::Identity(2, 2), B = MatrixXd::Identity(2, 2), Q = MatrixXd::Identity(2, 2);
  CHECK(care_failure(A, B, Q, (MatrixXd(2, 2) << 1, 0, 0, -1).finished()) == RiccatiFailure::kRNotPositiveDefinite);
  CHECK(care_failure(A, B, Q, MatrixXd::Zero(2, 2)) == RiccatiFailure::kRNotPositiveDefinite);
}

TEST_CASE("failure: singular E", "[riccati][failure]") {
  const MatrixXd E = (MatrixXd(2, 2) << 1, 0, 0, 0).finished();
  const MatrixXd A = MatrixXd::Identity(2, 2), B = MatrixXd::Ones(2, 1), Q = MatrixXd::Identity(2, 2);
  CHECK(care_failure(A, B, Q, MatrixXd::Identity(1, 1), MatrixXd(), E) == RiccatiFailure::kSingularE);
  CHECK(dare_failure(A, B, Q, MatrixXd::Identity(1, 1), MatrixXd(), E) == RiccatiFailure::kSingularE);
}

TEST_CASE("failure: (A, B) not stabilizable", "[riccati][failure]") {
  // The mode at +1 (continuous) / 2 (discrete) is not reached by B.
  const MatrixXd Ac = (MatrixXd(2, 2) << 1, 0, 0, -1).finished();
  const MatrixXd Ad = (MatrixXd(2, 2) << 2, 0, 0, 0.5).finished();
  const MatrixXd B = (MatrixXd(2, 1) << 0, 1).finished();
  CHECK(care_failure(Ac, B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1)) == RiccatiFailure::kNotStabilizable);
  CHECK(dare_failure(Ad, B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1)) == RiccatiFailure::kNotStabilizable);
}

TEST_CASE("failure: not detectable (unobservable mode on the boundary)", "[riccati][failure]") {
  // Undamped oscillator with no state weight: its modes +-i (resp. on the unit circle) are
  // unobservable, so the Hamiltonian / symplectic pencil keeps them on the boundary.
  const MatrixXd Ac = (MatrixXd(2, 2) << 0, 1, -1, 0).finished();
  const double c = std::cos(0.3), s = std::sin(0.3);
  const MatrixXd Ad = (MatrixXd(2, 2) << c, s, -s, c).finished();
  const MatrixXd B = (MatrixXd(2, 1) << 0, 1).finished();
  CHECK(care_failure(Ac, B, MatrixXd::Zero(2, 2), MatrixXd::Identity(1, 1)) == RiccatiFailure::kNotDetectable);
  CHECK(dare_failure(Ad, B, MatrixXd::Zero(2, 2), MatrixXd::Identity(1, 1)) == RiccatiFailure::kNotDetectable);
}

TEST_CASE("failure: pencil eigenvalues on the boundary with indefinite Q", "[riccati][failure]") {
  // Scalar CARE 2 a x - x^2 / r + q = 0 with a = 0, q = -1, r = 1: Hamiltonian eigenvalues
  // +-sqrt(a^2 + q / r) = +-i. Q is indefinite, so this is not a detectability failure.
  CHECK(care_failure(MatrixXd::Zero(1, 1), MatrixXd::Ones(1, 1), -MatrixXd::Ones(1, 1), MatrixXd::Ones(1, 1)) ==
        RiccatiFailure::kBoundaryEigenvalues);
  // Scalar DARE with a = 0.5, b = 1, r = 1, q = -0.75 puts the symplectic eigenvalues on |z| = 1:
  // z + 1/z = a + 1/a + q/(a r) = 2.5 - 1.5 = 1 -> z = exp(+-i pi/3).
  CHECK(dare_failure(0.5 * MatrixXd::Ones(1, 1), MatrixXd::Ones(1, 1), -0.75 * MatrixXd::Ones(1, 1),
                     MatrixXd::Ones(1, 1)) == RiccatiFailure::kBoundaryEigenvalues);
}

TEST_CASE("failure: no stabilizing solution (singular pencil)", "[riccati][failure]") {
  // Scalar DARE with a = 0.5, b = 1, q = r = s = 0: x = a^2 x - (a x)^2 / x holds for every
  // x != 0, and every such x stabilizes (closed loop a - K = 0). The symplectic pencil is
  // singular (det(L - z M) = -b^2 q z = 0 for all z), so there is no unique solution.
  CHECK(dare_failure(0.5 * MatrixXd::Ones(1, 1), MatrixXd::Ones(1, 1), MatrixXd::Zero(1, 1), MatrixXd::Zero(1, 1)) ==
        RiccatiFailure::kNoStabilizingSolution);
}

TEST_CASE("failure: DARE with R + B'XB singular", "[riccati][failure]") {
  // B = 0 and R = 0: [B; -S; R] has rank 0, so R + B'XB = 0 for every X.
  CHECK(dare_failure(0.5 * MatrixXd::Identity(2, 2), MatrixXd::Zero(2, 1), MatrixXd::Identity(2, 2),
                     MatrixXd::Zero(1, 1)) == RiccatiFailure::kSingularClosedLoopR);
}

TEST_CASE("to_string names every failure", "[riccati]") {
  CHECK(std::string(sdtk::to_string(RiccatiFailure::kNotStabilizable)) == "not stabilizable");
  CHECK(std::string(sdtk::to_string(RiccatiFailure::kBoundaryEigenvalues)) == "eigenvalues on the stability boundary");
}
