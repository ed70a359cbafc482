#include "sdtk/synthesis/riccati_doubling.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <string>

#include "preconditions.h"

namespace sdtk {
namespace {

using Eigen::Index;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr int kMaxDoublings = 60;
constexpr double kStepTolerance = 1e-13;
constexpr double kMaxRelativeResidual = 1e-10;
// A controllable mode on the stability boundary makes SDA converge only linearly, to an X
// whose closed loop keeps that mode within ~2^-k of the boundary; such a loop is refused.
const double kStabilityMargin = std::sqrt(kEps);

enum class Equation { kContinuous, kDiscrete };

const char* solver_name(Equation eq) { return eq == Equation::kContinuous ? "care_doubling" : "dare_doubling"; }

[[noreturn]] void fail(Equation eq, RiccatiFailure failure, const std::string& message) {
  riccati_preconditions::fail(solver_name(eq), failure, message);
}

template <int N, int M>
RiccatiSolution solve(Equation eq, const Eigen::Matrix<double, N, N>& A, const Eigen::Matrix<double, N, M>& B,
                      const Eigen::Matrix<double, N, N>& Q, const Eigen::Matrix<double, M, M>& R,
                      const Eigen::Matrix<double, N, M>& S) {
  using MatN = Eigen::Matrix<double, N, N>;
  const char* solver = solver_name(eq);
  riccati_preconditions::require_problem_shapes(solver, A, B, Q, R);
  const Index n = A.rows(), m = B.cols();
  riccati_preconditions::require_shape(solver, "S", S, n, m);
  riccati_preconditions::require_symmetric(solver, "Q", Q);
  riccati_preconditions::require_symmetric(solver, "R", R);

  const Eigen::LLT<Eigen::Matrix<double, M, M>> r_llt(R);
  if (r_llt.info() != Eigen::Success || r_llt.rcond() <= m * kEps)
    fail(eq, RiccatiFailure::kRNotPositiveDefinite,
         "R is not positive definite (its Cholesky factorization fails or is singular)");
  const MatN I = MatN::Identity(n, n);
  const Eigen::Matrix<double, M, N> Rinv_St = r_llt.solve(S.transpose());
  MatN Ak = A - B * Rinv_St;
  MatN Hk = Q - S * Rinv_St;
  MatN Gk = B * r_llt.solve(B.transpose());
  Hk = (0.5 * (Hk + Hk.transpose())).eval();
  Gk = (0.5 * (Gk + Gk.transpose())).eval();

  if (eq == Equation::kContinuous) {
    // Cayley transform of the Hamiltonian [A -G; -Q -A'] to the symplectic pencil
    // (Chu, Fan, Lin 2005): with A_g = A - gamma I and W = A_g' + Q A_g^-1 G,
    //   A_0 = I + 2 gamma W^-T,  G_0 = 2 gamma A_g^-1 G W^-1,  H_0 = 2 gamma W^-1 Q A_g^-1.
    double gamma = std::max(1.0, Ak.norm() / std::sqrt(static_cast<double>(n)));
    gamma = std::max(gamma, Ak.diagonal().cwiseAbs().maxCoeff());
    const MatN Ag = Ak - gamma * I;
    const Eigen::PartialPivLU<MatN> ag_lu(Ag);
    if (!(ag_lu.rcond() > n * kEps))
      fail(eq, RiccatiFailure::kNoStabilizingSolution,
           fmt::format("A - gamma I is singular for gamma = {:.3g}", gamma));
    const MatN Ag_inv_G = ag_lu.solve(Gk);
    const MatN W = Ag.transpose() + Hk * Ag_inv_G;
    const Eigen::PartialPivLU<MatN> wt_lu(W.transpose());
    if (!(wt_lu.rcond() > n * kEps))
      fail(eq, RiccatiFailure::kNoStabilizingSolution,
           fmt::format("the Cayley transform is singular for gamma = {:.3g}", gamma));
    const MatN Q_Ag_inv = Eigen::PartialPivLU<MatN>(Ag.transpose()).solve(Hk).transpose();
    Ak = I + 2 * gamma * wt_lu.solve(I);
    Gk = 2 * gamma * wt_lu.solve(Ag_inv_G.transpose()).transpose();
    Hk = 2 * gamma * Eigen::PartialPivLU<MatN>(W).solve(Q_Ag_inv);
    Hk = (0.5 * (Hk + Hk.transpose())).eval();
    Gk = (0.5 * (Gk + Gk.transpose())).eval();
  }

  double rcond = 0;
  bool converged = false;
  for (int k = 0; k < kMaxDoublings && !converged; ++k) {
    const Eigen::PartialPivLU<MatN> w_lu(I + Gk * Hk);
    rcond = w_lu.rcond();
    if (!(rcond > n * kEps))
      fail(eq, RiccatiFailure::kNoStabilizingSolution,
           fmt::format("I + G_k H_k is singular at doubling {} (rcond = {:.3g})", k, rcond));
    const MatN V1 = w_lu.solve(Ak);  // W^-1 A_k
    const MatN V2 = w_lu.solve(Gk);  // W^-1 G_k
    MatN H_next = Hk + V1.transpose() * Hk * Ak;  // A' W^-T H A = A' H W^-1 A
    Gk += Ak * V2 * Ak.transpose();
    Ak = (Ak * V1).eval();
    H_next = (0.5 * (H_next + H_next.transpose())).eval();
    Gk = (0.5 * (Gk + Gk.transpose())).eval();
    if (!H_next.allFinite())
      fail(eq, RiccatiFailure::kNoStabilizingSolution, fmt::format("the iteration diverged at doubling {}", k));
    converged = (H_next - Hk).norm() <= kStepTolerance * H_next.norm();
    Hk = H_next;
  }
  if (!converged)
    fail(eq, RiccatiFailure::kNoStabilizingSolution,
         fmt::format("no convergence in {} doublings", kMaxDoublings));

  RiccatiSolution s;
  s.X = Hk;
  const Eigen::MatrixXd E = Eigen::MatrixXd::Identity(n, n);
  if (eq == Equation::kDiscrete) {
    const Eigen::LDLT<Eigen::Matrix<double, M, M>> ldlt(R + B.transpose() * Hk * B);
    if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > m * kEps))
      fail(eq, RiccatiFailure::kSingularClosedLoopR, "R + B'XB is singular");
    s.K = ldlt.solve(B.transpose() * Hk * A + S.transpose());
    s.relative_residual = dare_relative_residual(A, B, Q, R, S, E, s.X);
  } else {
    s.K = r_llt.solve(B.transpose() * Hk + S.transpose());
    s.relative_residual = care_relative_residual(A, B, Q, R, S, E, s.X);
  }
  if (!(s.relative_residual <= kMaxRelativeResidual))
    fail(eq, RiccatiFailure::kNoStabilizingSolution,
         fmt::format("relative residual {:.3g} above {:.0e}", s.relative_residual, kMaxRelativeResidual));

  const Eigen::MatrixXd closed_loop = A - B * s.K;
  s.closed_loop_eigenvalues = Eigen::EigenSolver<Eigen::MatrixXd>(closed_loop, false).eigenvalues();
  for (const auto& lambda : s.closed_loop_eigenvalues) {
    const bool stable = eq == Equation::kDiscrete
                            ? std::abs(lambda) < 1.0 - kStabilityMargin
                            : lambda.real() < -kStabilityMargin * std::max(1.0, std::abs(lambda));
    if (!stable)
      fail(eq, RiccatiFailure::kNoStabilizingSolution,
           fmt::format("closed-loop eigenvalue {:.6g}{:+.6g}i is not strictly stable", lambda.real(),
                       lambda.imag()));
  }
  s.rcond = rcond;
  return s;
}

Eigen::MatrixXd cross_term(const Eigen::Ref<const Eigen::MatrixXd>& S, Index n, Index m) {
  return S.size() > 0 ? Eigen::MatrixXd(S) : Eigen::MatrixXd::Zero(n, m);
}

}  // namespace

RiccatiSolution dare_doubling(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                              const Eigen::Ref<const Eigen::MatrixXd>& S) {
  return solve<Eigen::Dynamic, Eigen::Dynamic>(Equation::kDiscrete, A, B, Q, R, cross_term(S, A.rows(), B.cols()));
}

RiccatiSolution care_doubling(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                              const Eigen::Ref<const Eigen::MatrixXd>& S) {
  return solve<Eigen::Dynamic, Eigen::Dynamic>(Equation::kContinuous, A, B, Q, R,
                                               cross_term(S, A.rows(), B.cols()));
}

template <int N, int M>
RiccatiSolution dare_doubling_fixed(const Eigen::Matrix<double, N, N>& A, const Eigen::Matrix<double, N, M>& B,
                              const Eigen::Matrix<double, N, N>& Q, const Eigen::Matrix<double, M, M>& R,
                              const Eigen::Matrix<double, N, M>& S) {
  return solve<N, M>(Equation::kDiscrete, A, B, Q, R, S);
}

template <int N, int M>
RiccatiSolution care_doubling_fixed(const Eigen::Matrix<double, N, N>& A, const Eigen::Matrix<double, N, M>& B,
                              const Eigen::Matrix<double, N, N>& Q, const Eigen::Matrix<double, M, M>& R,
                              const Eigen::Matrix<double, N, M>& S) {
  return solve<N, M>(Equation::kContinuous, A, B, Q, R, S);
}

#define SDTK_DOUBLING_SIZE(N, M)                                                                          \
  template RiccatiSolution dare_doubling_fixed<N, M>(                                                          \
      const Eigen::Matrix<double, N, N>&, const Eigen::Matrix<double, N, M>&,                              \
      const Eigen::Matrix<double, N, N>&, const Eigen::Matrix<double, M, M>&,                              \
      const Eigen::Matrix<double, N, M>&);                                                               \
  template RiccatiSolution care_doubling_fixed<N, M>(                                                          \
      const Eigen::Matrix<double, N, N>&, const Eigen::Matrix<double, N, M>&,                              \
      const Eigen::Matrix<double, N, N>&, const Eigen::Matrix<double, M, M>&,                              \
      const Eigen::Matrix<double, N, M>&);
SDTK_DOUBLING_SIZE(2, 1)
SDTK_DOUBLING_SIZE(5, 1)
#undef SDTK_DOUBLING_SIZE

}  // namespace sdtk
