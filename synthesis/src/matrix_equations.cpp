// lyap / dlyap (matrix_equations.h): one generalized Bartels-Stewart kernel for
// A1 X B1 + A2 X B2 + Q = 0 on the complex generalized Schur forms of (A1, A2) and (B1, B2).
#include "sdtk/synthesis/matrix_equations.h"

#include <complex>
#define lapack_complex_float std::complex<float>
#define lapack_complex_double std::complex<double>
#include <lapacke.h>

#include <algorithm>
#include <fmt/format.h>
#include <limits>

namespace sdtk {
namespace {

using Eigen::Index;
using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using Complex = std::complex<double>;

constexpr double kEps = std::numeric_limits<double>::epsilon();

/// (P, R) = Left (S, T) Right^H with S, T upper triangular.
struct ComplexQz {
  MatrixXcd S, T, left, right;
};

ComplexQz complex_qz(const char* fn, const MatrixXd& P, const MatrixXd& R) {
  const Index n = P.rows();
  ComplexQz qz{P.cast<Complex>(), R.cast<Complex>(), MatrixXcd(n, n), MatrixXcd(n, n)};
  Eigen::VectorXcd alpha(n), beta(n);
  lapack_int sdim = 0;
  const lapack_int info = LAPACKE_zgges(LAPACK_COL_MAJOR, 'V', 'V', 'N', nullptr, n, qz.S.data(), n, qz.T.data(), n,
                                        &sdim, alpha.data(), beta.data(), qz.left.data(), n, qz.right.data(), n);
  if (info != 0)
    throw LyapunovError(LyapunovFailure::kSchurFailed,
                        fmt::format("{}: the QZ iteration (zgges) failed, info {}", fn, info));
  return qz;
}

struct Equation {
  const char* fn;
  MatrixXd A1, B1, A2, B2;
  const char* uniqueness;  ///< the eigenvalue condition, for the message
};

MatrixEquationSolution solve(const Equation& eq, const MatrixXd& Q, bool symmetric) {
  const Index n = eq.A1.rows(), m = eq.B1.rows();
  const ComplexQz a = complex_qz(eq.fn, eq.A1, eq.A2);
  const ComplexQz b = complex_qz(eq.fn, eq.B1, eq.B2);

  const double scale = eq.A1.norm() * eq.B1.norm() + eq.A2.norm() * eq.B2.norm();
  const double tolerance = 100.0 * std::max(n, m) * kEps * scale;
  double d_min = std::numeric_limits<double>::infinity(), d_max = 0.0;
  for (Index j = 0; j < m; ++j) {
    for (Index i = 0; i < n; ++i) {
      const double d = std::abs(b.S(j, j) * a.S(i, i) + b.T(j, j) * a.T(i, i));
      d_min = std::min(d_min, d);
      d_max = std::max(d_max, d);
      if (!(d > tolerance))
        throw LyapunovError(LyapunovFailure::kNotUnique,
                            fmt::format("{}: the equation has no unique solution ({}; coefficient {:.3g} against "
                                        "the data's scale {:.3g})",
                                        eq.fn, eq.uniqueness, d, scale));
    }
  }

  // S1 Y S2 + T1 Y T2 = C, column j: (S2_jj S1 + T2_jj T1) y_j = c_j - S1 (Y S2)_<j - T1 (Y T2)_<j.
  const MatrixXcd C = -(a.left.adjoint() * Q.cast<Complex>() * b.right);
  MatrixXcd Y(n, m);
  for (Index j = 0; j < m; ++j) {
    Eigen::VectorXcd rhs = C.col(j);
    if (j > 0) {
      rhs -= a.S * (Y.leftCols(j) * b.S.col(j).head(j));
      rhs -= a.T * (Y.leftCols(j) * b.T.col(j).head(j));
    }
    const MatrixXcd M = b.S(j, j) * a.S + b.T(j, j) * a.T;
    Y.col(j) = M.triangularView<Eigen::Upper>().solve(rhs);
  }
  MatrixEquationSolution s;
  s.X = (a.right * Y * b.left.adjoint()).real();
  if (symmetric) s.X = (0.5 * (s.X + s.X.transpose())).eval();
  const MatrixXd first = eq.A1 * s.X * eq.B1, second = eq.A2 * s.X * eq.B2;
  const double terms = first.norm() + second.norm() + Q.norm();
  const double f = (first + second + Q).norm();
  s.relative_residual = terms > 0.0 ? f / terms : f;
  s.rcond = d_max > 0.0 ? d_min / d_max : 0.0;
  return s;
}

void require_matrix(const char* fn, const char* name, const Eigen::Ref<const MatrixXd>& M, Index rows, Index cols) {
  if (M.rows() != rows || M.cols() != cols)
    throw InputError(fmt::format("{}: {} is {}x{}, expected {}x{}", fn, name, M.rows(), M.cols(), rows, cols));
  if (!M.allFinite()) throw InputError(fmt::format("{}: {} has a NaN or Inf entry", fn, name));
}

/// Checks shapes and finiteness; returns m (the order of B, or n without B).
Index validate(const char* fn, const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& Q,
               const Eigen::Ref<const MatrixXd>& B, const Eigen::Ref<const MatrixXd>& E) {
  const Index n = A.rows();
  if (n == 0 || A.cols() != n)
    throw InputError(fmt::format("{}: A is {}x{}, expected square and non-empty", fn, A.rows(), A.cols()));
  require_matrix(fn, "A", A, n, n);
  if (B.size() > 0 && E.size() > 0)
    throw InputError(fmt::format("{}: give B (Sylvester) or E (descriptor), not both", fn));
  Index m = n;
  if (B.size() > 0) {
    m = B.rows();
    if (B.cols() != m) throw InputError(fmt::format("{}: B is {}x{}, expected square", fn, B.rows(), B.cols()));
    require_matrix(fn, "B", B, m, m);
  }
  if (E.size() > 0) require_matrix(fn, "E", E, n, n);
  require_matrix(fn, "Q", Q, n, m);
  return m;
}

bool is_symmetric(const Eigen::Ref<const MatrixXd>& Q) {
  return Q.rows() == Q.cols() && (Q - Q.transpose()).cwiseAbs().maxCoeff() <= 1e-14 * Q.cwiseAbs().maxCoeff();
}

}  // namespace

MatrixEquationSolution lyap(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& Q,
                            const Eigen::Ref<const Eigen::MatrixXd>& B, const Eigen::Ref<const Eigen::MatrixXd>& E) {
  const Index n = A.rows(), m = validate("lyap", A, Q, B, E);
  const MatrixXd In = MatrixXd::Identity(n, n), Im = MatrixXd::Identity(m, m);
  if (B.size() > 0) return solve({"lyap", A, Im, In, B, "an eigenvalue of A plus one of B is zero"}, Q, false);
  const bool symmetric = is_symmetric(Q);
  if (E.size() > 0)
    return solve({"lyap", A, E.transpose(), E, A.transpose(), "two eigenvalues of (A, E) sum to zero"}, Q, symmetric);
  return solve({"lyap", A, In, In, A.transpose(), "two eigenvalues of A sum to zero"}, Q, symmetric);
}

MatrixEquationSolution dlyap(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& Q,
                             const Eigen::Ref<const Eigen::MatrixXd>& B, const Eigen::Ref<const Eigen::MatrixXd>& E) {
  const Index n = A.rows(), m = validate("dlyap", A, Q, B, E);
  const MatrixXd In = MatrixXd::Identity(n, n), Im = MatrixXd::Identity(m, m);
  if (B.size() > 0) return solve({"dlyap", A, B, -In, Im, "an eigenvalue of A times one of B is 1"}, Q, false);
  const bool symmetric = is_symmetric(Q);
  if (E.size() > 0)
    return solve({"dlyap", A, A.transpose(), -E, E.transpose(), "two eigenvalues of (A, E) have product 1"}, Q,
                 symmetric);
  return solve({"dlyap", A, A.transpose(), -In, In, "two eigenvalues of A have product 1"}, Q, symmetric);
}

}  // namespace sdtk
