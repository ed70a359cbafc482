// lyap / dlyap (Octave conventions) against SLICOT (SB03MD, SB04MD, SB04QD, SG03AD), a closed
// form with a non-stable A (SB03MD's documented example), the residual and the refusals.
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>
#include <random>

#include "sdtk/model/error.h"
#include "sdtk/synthesis/matrix_equations.h"
#include "slicot_routines.h"
#include "support.h"

using Eigen::MatrixXd;
using sdtk::test::random_matrix;
using sdtk::test::relative_difference;

namespace {

constexpr double kTolerance = 1e-10;  // relative difference to SLICOT on well-conditioned data

/// SB03MD with TRANA = 'T': A X + X A' = C ('C') or A X A' - X = C ('D').
MatrixXd sb03md(char dico, MatrixXd A, MatrixXd C) {
  const int n = static_cast<int>(A.rows()), ldwork = 10 * n * n + 64;
  MatrixXd U(n, n);
  std::vector<double> wr(n), wi(n), dwork(ldwork);
  std::vector<int> iwork(n * n + 1);
  double scale = 0, sep = 0, ferr = 0;
  int info = 0;
  const char job = 'X', fact = 'N', trana = 'T';
  sb03md_(&dico, &job, &fact, &trana, &n, A.data(), &n, U.data(), &n, C.data(), &n, &scale, &sep, &ferr, wr.data(),
          wi.data(), iwork.data(), dwork.data(), &ldwork, &info, 1, 1, 1, 1);
  REQUIRE(info == 0);
  return C / scale;
}

/// SB04MD: A X + X B = C.  SB04QD: X + A X B = C.
MatrixXd sb04(bool discrete, MatrixXd A, MatrixXd B, MatrixXd C) {
  const int n = static_cast<int>(A.rows()), m = static_cast<int>(B.rows());
  const int ldwork = 2 * n * n + 9 * n + 5 * m + n + m + 64;
  MatrixXd Z(m, m);
  std::vector<double> dwork(ldwork);
  std::vector<int> iwork(4 * n + 1);
  int info = 0;
  (discrete ? sb04qd_ : sb04md_)(&n, &m, A.data(), &n, B.data(), &m, C.data(), &n, Z.data(), &m, iwork.data(),
                                 dwork.data(), &ldwork, &info);
  REQUIRE(info == 0);
  return C;
}

/// SG03AD with TRANS = 'T': A X E' + E X A' = Y ('C') or A X A' - E X E' = Y ('D'), Y symmetric.
MatrixXd sg03ad(char dico, MatrixXd A, MatrixXd E, MatrixXd Y) {
  const int n = static_cast<int>(A.rows()), ldwork = 8 * n * n + 16 * n + 64;
  MatrixXd Qz(n, n), Z(n, n);
  std::vector<double> ar(n), ai(n), beta(n), dwork(ldwork);
  std::vector<int> iwork(n * n + 1);
  double scale = 0, sep = 0, ferr = 0;
  int info = 0;
  const char job = 'X', fact = 'N', trans = 'T', uplo = 'U';
  sg03ad_(&dico, &job, &fact, &trans, &uplo, &n, A.data(), &n, E.data(), &n, Qz.data(), &n, Z.data(), &n, Y.data(), &n,
          &scale, &sep, &ferr, ar.data(), ai.data(), beta.data(), iwork.data(), dwork.data(), &ldwork, &info, 1, 1, 1,
          1, 1);
  REQUIRE(info == 0);
  MatrixXd X = Y.triangularView<Eigen::Upper>();
  X = (X + X.transpose()).eval();
  X.diagonal() /= 2.0;
  return X / scale;
}

MatrixXd random_symmetric(std::mt19937& rng, int n) {
  const MatrixXd G = random_matrix(rng, n, n);
  return G + G.transpose();
}

}  // namespace

TEST_CASE("lyap A X + X A' + Q = 0 matches SB03MD, also for a non-stable A", "[lyap]") {
  std::mt19937 rng(11);
  for (int n : {1, 2, 3, 5, 8, 13}) {
    const MatrixXd A = random_matrix(rng, n, n) + 0.5 * MatrixXd::Identity(n, n);  // eigenvalues on both sides
    const MatrixXd Q = random_symmetric(rng, n);
    const auto s = sdtk::lyap(A, Q);
    INFO("n = " << n << ", residual " << s.relative_residual);
    CHECK(relative_difference(s.X, sb03md('C', A, -Q)) < kTolerance);
    CHECK(s.relative_residual < 1e-14);
    CHECK((s.X - s.X.transpose()).norm() == 0.0);
    CHECK(s.rcond > 0.0);
  }
}

TEST_CASE("lyap with B (Sylvester A X + X B + Q = 0) matches SB04MD for rectangular X", "[lyap]") {
  std::mt19937 rng(12);
  for (auto [n, m] : {std::pair{1, 1}, {2, 3}, {4, 2}, {7, 5}, {10, 10}}) {
    const MatrixXd A = random_matrix(rng, n, n), B = random_matrix(rng, m, m) + 4.0 * MatrixXd::Identity(m, m);
    const MatrixXd Q = random_matrix(rng, n, m);
    const auto s = sdtk::lyap(A, Q, B);
    INFO("n = " << n << ", m = " << m);
    REQUIRE(s.X.rows() == n);
    REQUIRE(s.X.cols() == m);
    CHECK(relative_difference(s.X, sb04(false, A, B, -Q)) < kTolerance);
    CHECK((A * s.X + s.X * B + Q).norm() <= 1e-13 * (A.norm() + B.norm()) * s.X.norm() + 1e-13 * Q.norm());
  }
}

TEST_CASE("lyap with E (A X E' + E X A' + Q = 0) matches SG03AD", "[lyap]") {
  std::mt19937 rng(13);
  for (int n : {1, 2, 4, 9}) {
    const MatrixXd A = random_matrix(rng, n, n) - 3.0 * MatrixXd::Identity(n, n);
    const MatrixXd E = random_matrix(rng, n, n) + 3.0 * MatrixXd::Identity(n, n);
    const MatrixXd Q = random_symmetric(rng, n);
    const auto s = sdtk::lyap(A, Q, MatrixXd(), E);
    INFO("n = " << n);
    CHECK(relative_difference(s.X, sg03ad('C', A, E, -Q)) < kTolerance);
    CHECK(s.relative_residual < 1e-14);
  }
}

TEST_CASE("dlyap A X A' - X + Q = 0 reproduces SB03MD's example with an unstable A", "[lyap]") {
  // SB03MD documentation example (DICO = 'D'): A'XA - X = C with eigenvalues of A 2, 3, 4
  // (not stable) and the integer solution below. In Octave's convention that is dlyap(A', -C).
  MatrixXd A(3, 3), C(3, 3), X(3, 3);
  A << 3, 1, 1, 1, 3, 0, 0, 0, 3;
  C << 25, 24, 15, 24, 32, 8, 15, 8, 40;
  X << 2, 1, 1, 1, 3, 0, 1, 0, 4;
  const auto s = sdtk::dlyap(A.transpose(), -C);
  CHECK(relative_difference(s.X, X) < 1e-14);
  std::mt19937 rng(14);
  for (int n : {1, 2, 3, 6, 11}) {
    const MatrixXd An = random_matrix(rng, n, n);  // spectral radius about sqrt(n): mostly unstable
    const MatrixXd Q = random_symmetric(rng, n);
    const auto r = sdtk::dlyap(An, Q);
    INFO("n = " << n);
    CHECK(relative_difference(r.X, sb03md('D', An, -Q)) < 1e-9);
    CHECK(r.relative_residual < 1e-14);
  }
}

TEST_CASE("dlyap with B (A X B - X + Q = 0) matches SB04QD, with E matches SG03AD", "[lyap]") {
  std::mt19937 rng(15);
  for (auto [n, m] : {std::pair{1, 1}, {3, 2}, {2, 5}, {8, 8}}) {
    const MatrixXd A = random_matrix(rng, n, n), B = random_matrix(rng, m, m), Q = random_matrix(rng, n, m);
    const auto s = sdtk::dlyap(A, Q, B);
    INFO("n = " << n << ", m = " << m);
    CHECK(relative_difference(s.X, sb04(true, -A, B, Q)) < 1e-9);  // X + (-A) X B = Q
    CHECK(s.relative_residual < 1e-14);
  }
  for (int n : {1, 3, 7}) {
    const MatrixXd A = random_matrix(rng, n, n), E = random_matrix(rng, n, n) + 3.0 * MatrixXd::Identity(n, n);
    const MatrixXd Q = random_symmetric(rng, n);
    const auto s = sdtk::dlyap(A, Q, MatrixXd(), E);
    INFO("n = " << n);
    CHECK(relative_difference(s.X, sg03ad('D', A, E, -Q)) < 1e-9);
    CHECK(s.relative_residual < 1e-14);
  }
}

TEST_CASE("lyap and dlyap refuse equations without a unique solution and bad shapes", "[lyap]") {
  MatrixXd A(2, 2);
  A << 1, 0, 0, -1;  // 1 + (-1) = 0
  const MatrixXd I = MatrixXd::Identity(2, 2);
  try {
    sdtk::lyap(A, I);
    FAIL("no error");
  } catch (const sdtk::LyapunovError& e) {
    CHECK(e.failure() == sdtk::LyapunovFailure::kNotUnique);
    CHECK_THAT(e.what(), Catch::Contains("sum to zero"));
  }
  MatrixXd D(2, 2);
  D << 2, 0, 0, 0.5;  // 2 * 0.5 = 1
  CHECK_THROWS_AS(sdtk::dlyap(D, I), sdtk::LyapunovError);
  CHECK_THROWS_AS(sdtk::lyap(A, I, -A), sdtk::LyapunovError);  // eigenvalue of A plus one of B = 0
  CHECK_THROWS_AS(sdtk::dlyap(D, I, D), sdtk::LyapunovError);  // 2 * 0.5 = 1
  CHECK_THROWS_AS(sdtk::lyap(A, MatrixXd::Identity(3, 3)), sdtk::InputError);
  CHECK_THROWS_AS(sdtk::lyap(A, I, I, I), sdtk::InputError);
  CHECK_THROWS_AS(sdtk::lyap(MatrixXd(2, 3), I), sdtk::InputError);
  MatrixXd nan = I;
  nan(0, 1) = std::nan("");
  CHECK_THROWS_AS(sdtk::dlyap(nan, I), sdtk::InputError);
}
