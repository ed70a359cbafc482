#include "sdtk/synthesis/lyapunov.h"

#include <complex>
#define lapack_complex_float std::complex<float>
#define lapack_complex_double std::complex<double>
#include <lapacke.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <fmt/format.h>
#include <limits>

#include "sdtk/model/error.h"

namespace sdtk {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;

constexpr double kEps = std::numeric_limits<double>::epsilon();

void check_input(const char* what, const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& Q) {
  if (A.rows() != A.cols() || A.rows() == 0)
    throw InputError(fmt::format("{}: A is {}x{}, expected square and non-empty", what, A.rows(), A.cols()));
  if (Q.rows() != A.rows() || Q.cols() != A.rows())
    throw InputError(
        fmt::format("{}: Q is {}x{}, expected {}x{} like A", what, Q.rows(), Q.cols(), A.rows(), A.rows()));
  if (!A.allFinite() || !Q.allFinite()) throw InputError(fmt::format("{}: A or Q has a non-finite entry", what));
  const double q = Q.cwiseAbs().maxCoeff();
  if ((Q - Q.transpose()).cwiseAbs().maxCoeff() > 1e-12 * q)
    throw InputError(fmt::format("{}: Q is not symmetric", what));
}

/// Start index and size (1 or 2) of each diagonal block of a real Schur form.
std::vector<std::pair<Index, Index>> schur_blocks(const MatrixXd& T) {
  std::vector<std::pair<Index, Index>> blocks;
  for (Index k = 0; k < T.rows();) {
    const Index size = (k + 1 < T.rows() && T(k + 1, k) != 0.0) ? 2 : 1;
    blocks.emplace_back(k, size);
    k += size;
  }
  return blocks;
}

Eigen::VectorXcd schur_eigenvalues(const MatrixXd& T) {
  Eigen::VectorXcd lambda(T.rows());
  for (const auto& [k, size] : schur_blocks(T)) {
    if (size == 1) {
      lambda(k) = T(k, k);
    } else {
      const double p = 0.5 * (T(k, k) + T(k + 1, k + 1));
      const double det = T(k, k) * T(k + 1, k + 1) - T(k, k + 1) * T(k + 1, k);
      const std::complex<double> root = std::sqrt(std::complex<double>(p * p - det));
      lambda(k) = p + root;
      lambda(k + 1) = p - root;
    }
  }
  return lambda;
}

MatrixXd symmetrized(const MatrixXd& X) { return 0.5 * (X + X.transpose()); }

}  // namespace

Eigen::MatrixXd lyapunov(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& Q) {
  check_input("lyapunov", A, Q);
  const Index n = A.rows();
  Eigen::RealSchur<MatrixXd> schur(A);
  if (schur.info() != Eigen::Success) throw NumericalError("lyapunov: Schur decomposition of A failed");
  const MatrixXd& T = schur.matrixT();
  const MatrixXd& U = schur.matrixU();

  // Unique solvability: no lambda_i + lambda_j = 0, judged against the size of A.
  const Eigen::VectorXcd lambda = schur_eigenvalues(T);
  const double tol = 100.0 * n * kEps * std::max(A.norm(), std::numeric_limits<double>::min());
  for (Index i = 0; i < n; ++i)
    for (Index j = i; j < n; ++j)
      if (std::abs(lambda(i) + lambda(j)) <= tol)
        throw NumericalError(
            fmt::format("lyapunov: A has eigenvalues {:.6g}{:+.6g}i and {:.6g}{:+.6g}i that sum to zero, so "
                        "A X + X A' + Q = 0 has no unique solution",
                        lambda(i).real(), lambda(i).imag(), lambda(j).real(), lambda(j).imag()));

  MatrixXd C = -(U.transpose() * Q * U);
  double scale = 1.0;
  const lapack_int info =
      LAPACKE_dtrsyl(LAPACK_COL_MAJOR, 'N', 'T', 1, n, n, T.data(), n, T.data(), n, C.data(), n, &scale);
  if (info < 0) throw NumericalError(fmt::format("lyapunov: dtrsyl argument {} invalid", -info));
  if (info == 1)
    throw NumericalError("lyapunov: A has eigenvalues close to lambda_i + lambda_j = 0 (dtrsyl had to perturb)");
  return symmetrized(U * C * U.transpose() / scale);
}

Eigen::MatrixXd discrete_lyapunov(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                  const Eigen::Ref<const Eigen::MatrixXd>& Q) {
  check_input("discrete_lyapunov", A, Q);
  const Index n = A.rows();
  Eigen::RealSchur<MatrixXd> schur(A);
  if (schur.info() != Eigen::Success) throw NumericalError("discrete_lyapunov: Schur decomposition of A failed");
  const MatrixXd& T = schur.matrixT();
  const MatrixXd& U = schur.matrixU();

  const Eigen::VectorXcd lambda = schur_eigenvalues(T);
  const double tol = 100.0 * n * kEps * std::max(1.0, A.norm() * A.norm());
  for (Index i = 0; i < n; ++i)
    for (Index j = i; j < n; ++j)
      if (std::abs(lambda(i) * lambda(j) - 1.0) <= tol)
        throw NumericalError(
            fmt::format("discrete_lyapunov: A has eigenvalues {:.6g}{:+.6g}i and {:.6g}{:+.6g}i with product 1, "
                        "so A X A' - X + Q = 0 has no unique solution",
                        lambda(i).real(), lambda(i).imag(), lambda(j).real(), lambda(j).imag()));

  // T Y T' - Y = -C with C = U'QU, solved block column by block column from the last one
  // (Barraud's recursion): column block j only involves the blocks of Y right of and below it.
  const MatrixXd C = U.transpose() * Q * U;
  MatrixXd Y = MatrixXd::Zero(n, n);
  const auto blocks = schur_blocks(T);
  for (auto bj = blocks.rbegin(); bj != blocks.rend(); ++bj) {
    const auto [j, nj] = *bj;
    const Index after_j = j + nj;
    MatrixXd F = -C.middleCols(j, nj);
    if (after_j < n) {
      const MatrixXd G = Y.rightCols(n - after_j) * T.block(j, after_j, nj, n - after_j).transpose();
      F -= T * G;
    }
    const MatrixXd Tjj = T.block(j, j, nj, nj);
    for (auto bi = blocks.rbegin(); bi != blocks.rend(); ++bi) {
      const auto [i, ni] = *bi;
      const Index after_i = i + ni;
      MatrixXd H = F.middleRows(i, ni);
      if (after_i < n)
        H -= T.block(i, after_i, ni, n - after_i) * Y.block(after_i, j, n - after_i, nj) * Tjj.transpose();
      // T_ii Y_ij T_jj' - Y_ij = H  <=>  (T_jj kron T_ii - I) vec(Y_ij) = vec(H).
      const MatrixXd Tii = T.block(i, i, ni, ni);
      MatrixXd K(ni * nj, ni * nj);
      for (Index c = 0; c < nj; ++c)
        for (Index d = 0; d < nj; ++d) K.block(c * ni, d * ni, ni, ni) = Tjj(c, d) * Tii;
      K -= MatrixXd::Identity(ni * nj, ni * nj);
      const Eigen::FullPivLU<MatrixXd> lu(K);
      if (!lu.isInvertible())
        throw NumericalError("discrete_lyapunov: singular block equation (eigenvalues with product 1)");
      const Eigen::VectorXd y = lu.solve(Eigen::Map<const Eigen::VectorXd>(H.data(), ni * nj));
      Y.block(i, j, ni, nj) = Eigen::Map<const MatrixXd>(y.data(), ni, nj);
    }
  }
  return symmetrized(U * Y * U.transpose());
}

double h2_norm(const StateSpace& sys, std::string* reason) {
  sys.validate("h2_norm");
  const double inf = std::numeric_limits<double>::infinity();
  auto infinite = [&](const std::string& why) {
    if (reason) *reason = why;
    return inf;
  };
  if (reason) reason->clear();
  if (sys.states() == 0) {
    if (!sys.is_discrete() && sys.D.size() > 0 && sys.D.cwiseAbs().maxCoeff() > 0.0)
      return infinite("continuous system with D != 0 is not strictly proper");
    return sys.is_discrete() ? sys.D.norm() : 0.0;
  }
  const Eigen::VectorXcd poles = Eigen::EigenSolver<MatrixXd>(sys.A, false).eigenvalues();
  if (!sys.is_discrete()) {
    const double abscissa = poles.real().maxCoeff();
    if (abscissa >= 0.0) return infinite(fmt::format("unstable: a pole has real part {:.6g} >= 0", abscissa));
    if (sys.D.size() > 0 && sys.D.cwiseAbs().maxCoeff() > 0.0)
      return infinite("continuous system with D != 0 is not strictly proper");
    const MatrixXd Wc = lyapunov(sys.A, sys.B * sys.B.transpose());
    return std::sqrt(std::max(0.0, (sys.C * Wc * sys.C.transpose()).trace()));
  }
  const double radius = poles.cwiseAbs().maxCoeff();
  if (radius >= 1.0) return infinite(fmt::format("unstable: a pole has magnitude {:.6g} >= 1", radius));
  const MatrixXd Wc = discrete_lyapunov(sys.A, sys.B * sys.B.transpose());
  return std::sqrt(std::max(0.0, (sys.C * Wc * sys.C.transpose() + sys.D * sys.D.transpose()).trace()));
}

}  // namespace sdtk
