#pragma once
// Precondition checks shared by the Riccati solvers (riccati.cpp: QZ; riccati_doubling.cpp:
// SDA). Private to synthesis/src. Each check throws RiccatiError with its failure code and a
// message "<solver>: <what is wrong>", the solver being the refusing entry point's name
// ("care", "dare", "care_doubling", "dare_doubling").
#include <Eigen/Dense>
#include <fmt/format.h>

#include <string>

#include "sdtk/synthesis/riccati.h"

namespace sdtk::riccati_preconditions {

/// Throws RiccatiError(failure, "<solver>: <message>").
[[noreturn]] inline void fail(const char* solver, RiccatiFailure failure, const std::string& message) {
  throw RiccatiError(failure, fmt::format("{}: {}", solver, message));
}

/// M is rows x cols (kDimensionMismatch otherwise) with finite entries (kNonFinite).
template <class Derived>
void require_shape(const char* solver, const char* name, const Eigen::MatrixBase<Derived>& M, Eigen::Index rows,
                   Eigen::Index cols) {
  if (M.rows() != rows || M.cols() != cols)
    fail(solver, RiccatiFailure::kDimensionMismatch,
         fmt::format("{} is {}x{}, expected {}x{}", name, M.rows(), M.cols(), rows, cols));
  if (!M.allFinite()) fail(solver, RiccatiFailure::kNonFinite, fmt::format("{} has a NaN or Inf entry", name));
}

/// max |M - M'| <= 1e-12 max |M| (kNotSymmetric otherwise). M must be square.
template <class Derived>
void require_symmetric(const char* solver, const char* name, const Eigen::MatrixBase<Derived>& M) {
  const double asymmetry = (M - M.transpose()).cwiseAbs().maxCoeff();
  if (asymmetry > 1e-12 * M.cwiseAbs().maxCoeff())
    fail(solver, RiccatiFailure::kNotSymmetric,
         fmt::format("{} is not symmetric (max |{} - {}'| = {:.3g})", name, name, name, asymmetry));
}

/// The checks every Riccati problem starts with: A square and non-empty, B with at least one
/// column, then A n x n, B n x m, Q n x n, R m x m, all finite (kDimensionMismatch /
/// kNonFinite otherwise). S and E, optional in one solver and required in the other, are
/// left to the caller.
template <class DA, class DB, class DQ, class DR>
void require_problem_shapes(const char* solver, const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DB>& B,
                            const Eigen::MatrixBase<DQ>& Q, const Eigen::MatrixBase<DR>& R) {
  const Eigen::Index n = A.rows(), m = B.cols();
  if (n == 0 || A.cols() != n)
    fail(solver, RiccatiFailure::kDimensionMismatch,
         fmt::format("A is {}x{}, expected square and non-empty", A.rows(), A.cols()));
  if (m == 0) fail(solver, RiccatiFailure::kDimensionMismatch, "B has no columns (m = 0)");
  require_shape(solver, "A", A, n, n);
  require_shape(solver, "B", B, n, m);
  require_shape(solver, "Q", Q, n, n);
  require_shape(solver, "R", R, m, m);
}

}  // namespace sdtk::riccati_preconditions
