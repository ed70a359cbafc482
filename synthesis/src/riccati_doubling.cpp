// The public doubling solvers (riccati_doubling.h): checked entry points over the kernel of
// doubling_kernel.h, refusing what the kernel cannot verify.
#include "sdtk/synthesis/riccati_doubling.h"

#include <fmt/format.h>

#include <string>

#include "doubling_kernel.h"
#include "preconditions.h"

namespace sdtk {
namespace {

using doubling::Equation;
using Eigen::Index;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kMaxRelativeResidual = 1e-10;

const char* solver_name(Equation eq) { return eq == Equation::kContinuous ? "care_doubling" : "dare_doubling"; }

[[noreturn]] void fail(Equation eq, RiccatiFailure failure, const std::string& message) {
  riccati_preconditions::fail(solver_name(eq), failure, message);
}

template <class DA, class DB, class DQ, class DR, class DS>
void validate(Equation eq, const DA& A, const DB& B, const DQ& Q, const DR& R, const DS& S) {
  const char* solver = solver_name(eq);
  riccati_preconditions::require_problem_shapes(solver, A, B, Q, R);
  riccati_preconditions::require_shape(solver, "S", S, A.rows(), B.cols());
  riccati_preconditions::require_symmetric(solver, "Q", Q);
  riccati_preconditions::require_symmetric(solver, "R", R);
  const auto llt = R.llt();
  if (llt.info() != Eigen::Success || llt.rcond() <= B.cols() * kEps)
    fail(eq, RiccatiFailure::kRNotPositiveDefinite,
         "R is not positive definite (its Cholesky factorization fails or is singular)");
}

RiccatiSolution verified(Equation eq, doubling::Attempt a) {
  if (!a.ok) fail(eq, a.failure, a.why);
  if (!(a.solution.relative_residual <= kMaxRelativeResidual))
    fail(eq, RiccatiFailure::kNoStabilizingSolution,
         fmt::format("relative residual {:.3g} above {:.0e}", a.solution.relative_residual, kMaxRelativeResidual));
  return std::move(a.solution);
}

RiccatiSolution dynamic(Equation eq, const Eigen::Ref<const Eigen::MatrixXd>& A,
                        const Eigen::Ref<const Eigen::MatrixXd>& B, const Eigen::Ref<const Eigen::MatrixXd>& Q,
                        const Eigen::Ref<const Eigen::MatrixXd>& R, const Eigen::Ref<const Eigen::MatrixXd>& S) {
  const Eigen::MatrixXd Sm = S.size() > 0 ? Eigen::MatrixXd(S) : Eigen::MatrixXd::Zero(A.rows(), B.cols());
  validate(eq, A, B, Q, R, Sm);
  const Eigen::MatrixXd Qs = 0.5 * (Q + Q.transpose()), Rs = 0.5 * (R + R.transpose());
  return verified(eq, doubling::solve_any_size(eq, A, B, Qs, Rs, Sm));
}

template <int N, int M>
RiccatiSolution fixed(Equation eq, const Eigen::Matrix<double, N, N>& A, const Eigen::Matrix<double, N, M>& B,
                      const Eigen::Matrix<double, N, N>& Q, const Eigen::Matrix<double, M, M>& R,
                      const Eigen::Matrix<double, N, M>& S) {
  validate(eq, A, B, Q, R, S);
  const Eigen::Matrix<double, N, N> Qs = 0.5 * (Q + Q.transpose());
  const Eigen::Matrix<double, M, M> Rs = 0.5 * (R + R.transpose());
  return verified(eq, doubling::solve<N, M>(eq, A, B, Qs, Rs, S));
}

}  // namespace

RiccatiSolution dare_doubling(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                              const Eigen::Ref<const Eigen::MatrixXd>& S) {
  return dynamic(Equation::kDiscrete, A, B, Q, R, S);
}

RiccatiSolution care_doubling(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                              const Eigen::Ref<const Eigen::MatrixXd>& S) {
  return dynamic(Equation::kContinuous, A, B, Q, R, S);
}

template <int N, int M>
RiccatiSolution dare_doubling_fixed(const Eigen::Matrix<double, N, N>& A, const Eigen::Matrix<double, N, M>& B,
                                    const Eigen::Matrix<double, N, N>& Q, const Eigen::Matrix<double, M, M>& R,
                                    const Eigen::Matrix<double, N, M>& S) {
  return fixed<N, M>(Equation::kDiscrete, A, B, Q, R, S);
}

template <int N, int M>
RiccatiSolution care_doubling_fixed(const Eigen::Matrix<double, N, N>& A, const Eigen::Matrix<double, N, M>& B,
                                    const Eigen::Matrix<double, N, N>& Q, const Eigen::Matrix<double, M, M>& R,
                                    const Eigen::Matrix<double, N, M>& S) {
  return fixed<N, M>(Equation::kContinuous, A, B, Q, R, S);
}

#define SDTK_DOUBLING_SIZE(N, M)                                                                                  \
  template RiccatiSolution dare_doubling_fixed<N, M>(                                                             \
      const Eigen::Matrix<double, N, N>&, const Eigen::Matrix<double, N, M>&, const Eigen::Matrix<double, N, N>&, \
      const Eigen::Matrix<double, M, M>&, const Eigen::Matrix<double, N, M>&);                                    \
  template RiccatiSolution care_doubling_fixed<N, M>(                                                             \
      const Eigen::Matrix<double, N, N>&, const Eigen::Matrix<double, N, M>&, const Eigen::Matrix<double, N, N>&, \
      const Eigen::Matrix<double, M, M>&, const Eigen::Matrix<double, N, M>&);
SDTK_DOUBLING_SIZE(2, 1)
SDTK_DOUBLING_SIZE(5, 1)
#undef SDTK_DOUBLING_SIZE

}  // namespace sdtk
