#pragma once
// The structured doubling kernel behind riccati_doubling.h and the default path of care / dare
// (private to synthesis/src). One template for fixed-size (N, M known), bounded dynamic-size
// (N, M dynamic, at most MaxN x MaxM: the matrices on the stack too) and dynamic-size
// (Eigen::Dynamic) data; the fixed-size and the bounded ones allocate nothing on the heap but
// the result they copy out (X, K, the closed-loop eigenvalues: 3 allocations per solve, counted
// by tests/synthesis/allocations; docs/riccati.md, Session 10).
//
// Stages: (1) the cross term is removed and G = B R^-1 B' formed; (2) CARE only: the Cayley
// transform to a symplectic pencil; (3) doubling until the step is below 1e-9 relative (the
// error is then about the step squared); (4) up to two Newton steps ([Hewer1971] / [Kleinman1968]) on the
// true residual, each correction from a Smith iteration (CARE: after a Cayley transform of the
// closed loop), kept only if it lowers the residual; (5) verification: closed-loop eigenvalues
// strictly stable (sqrt(eps) margin); the caller decides whether the residual is good enough.
#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <string>

#include "sdtk/synthesis/riccati.h"

namespace sdtk::doubling {

enum class Equation { kContinuous, kDiscrete };

/// A solution, or the reason there is none (`failure` and `why`).
struct Attempt {
  bool ok = false;
  RiccatiSolution solution;
  RiccatiFailure failure = RiccatiFailure::kNoStabilizingSolution;
  std::string why;
  int doublings = 0;
};

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr int kMaxDoublings = 60;
constexpr double kStepTolerance = 1e-9;
constexpr int kMaxSmith = 14;  // 2^14 terms of the Stein series
constexpr int kNewtonSteps = 2;
// Newton polishing stops below this relative residual (SB02OD reaches 1e-16 .. 1e-15 on
// well-conditioned problems; the residual's own rounding is of that order).
constexpr double kPolishedResidual = 4 * kEps;

/// An R x C matrix with at most MR x MC entries: stack storage when MR and MC are fixed, also for
/// a dynamic R x C (Eigen's storage-order rule for row vectors).
template <int R, int C, int MR = R, int MC = C>
using Mat = Eigen::Matrix<double, R, C, (MR == 1 && MC != 1) ? Eigen::RowMajor : Eigen::ColMajor, MR, MC>;

/// N x N, N x M problems with at most MaxN x MaxM entries (MaxN = N, MaxM = M when fixed;
/// Eigen::Dynamic for heap storage).
template <int N, int M, int MaxN = N, int MaxM = M>
struct Kernel {
  using MatN = Mat<N, N, MaxN, MaxN>;
  using MatNM = Mat<N, M, MaxN, MaxM>;
  using MatMN = Mat<M, N, MaxM, MaxN>;
  using MatM = Mat<M, M, MaxM, MaxM>;

  Equation eq;
  const MatN& A;
  const MatNM& B;
  const MatN& Q;
  const MatM& R;
  const MatNM& S;
  Eigen::Index n, m;
  MatN I;

  Kernel(Equation e, const MatN& a, const MatNM& b, const MatN& q, const MatM& r, const MatNM& s)
      : eq(e), A(a), B(b), Q(q), R(r), S(s), n(a.rows()), m(b.cols()), I(MatN::Identity(n, n)) {}

  static MatN sym(const MatN& M_) { return 0.5 * (M_ + M_.transpose()); }

  /// Gain K(X), residual F(X) and the relative residual (definitions of riccati.h, E = I).
  /// False when the gain's matrix is singular.
  bool evaluate(const MatN& X, MatMN& K, MatN& F, double& relative) const {
    double terms = 0;
    if (eq == Equation::kContinuous) {
      const MatNM Nx = X * B + S;
      K = R.llt().solve(Nx.transpose());
      const MatN AtX = A.transpose() * X;
      const MatN NK = Nx * K;
      F = sym(AtX + AtX.transpose() - NK + Q);
      terms = Q.norm() + 2.0 * AtX.norm() + NK.norm();
    } else {
      const MatNM XB = X * B;
      const MatNM Nx = A.transpose() * XB + S;
      const MatM Gm = R + B.transpose() * XB;
      const Eigen::PartialPivLU<MatM> lu(Gm);
      if (!(lu.rcond() > m * kEps)) return false;
      K = lu.solve(Nx.transpose());
      const MatN AtXA = A.transpose() * X * A;
      const MatN NK = Nx * K;
      F = sym(AtXA - X - NK + Q);
      terms = Q.norm() + AtXA.norm() + X.norm() + NK.norm();
    }
    const double f = F.norm();
    relative = terms > 0.0 ? f / terms : f;
    return std::isfinite(relative);
  }

  /// sum_j T'^j M0 T^j by squaring (Smith), to about 1e-8 relative or kMaxSmith squarings.
  static MatN smith(MatN T, MatN D) {
    MatN work(T.rows(), T.cols()), increment(T.rows(), T.cols());
    for (int j = 0; j < kMaxSmith; ++j) {
      work.noalias() = T.transpose() * D;
      increment.noalias() = work * T;
      D += increment;
      if (!(increment.norm() > 1e-8 * D.norm())) break;
      work.noalias() = T * T;
      T.swap(work);
    }
    return sym(D);
  }

  /// Newton correction D for the closed loop Ac = A - B K with the residual F:
  /// DARE  Ac' D Ac - D + F = 0;  CARE  Ac' D + D Ac + F = 0, mapped to the Stein form by the
  /// Cayley transform T = (Ac - pI)^-1 (Ac + pI), M0 = 2p (Ac - pI)^-T F (Ac - pI)^-1.
  bool correction(const MatN& Ac, const MatN& F, MatN& D) const {
    if (eq == Equation::kDiscrete) {
      D = smith(Ac, F);
      return D.allFinite();
    }
    const double p = std::max(Ac.norm() / std::sqrt(static_cast<double>(n)), std::numeric_limits<double>::min());
    const Eigen::PartialPivLU<MatN> lu(Ac - p * I);
    if (!(lu.rcond() > n * kEps)) return false;
    const MatN inv = lu.inverse();
    D = smith(I + 2.0 * p * inv, 2.0 * p * inv.transpose() * F * inv);
    return D.allFinite();
  }

  /// Stages (1)-(3): the doubling iterate X0, or false with `why`.
  bool doubling(MatN& X, Attempt& a) const {
    const Eigen::LLT<MatM> r_llt(R);
    const MatMN Rinv_St = r_llt.solve(S.transpose());
    MatN Ak = A - B * Rinv_St;
    MatN Hk = sym(Q - S * Rinv_St);
    MatN Gk = sym(B * r_llt.solve(B.transpose()));
    if (eq == Equation::kContinuous) {
      // Cayley transform of the Hamiltonian [A -G; -Q -A'] ([ChuFanLin2005]): with
      // A_g = A - gamma I and W = A_g' + Q A_g^-1 G,
      //   A_0 = I + 2 gamma W^-T,  G_0 = 2 gamma A_g^-1 G W^-1,  H_0 = 2 gamma W^-1 Q A_g^-1.
      double gamma = std::max(1.0, Ak.norm() / std::sqrt(static_cast<double>(n)));
      gamma = std::max(gamma, Ak.diagonal().cwiseAbs().maxCoeff());
      const MatN Ag = Ak - gamma * I;
      const Eigen::PartialPivLU<MatN> ag_lu(Ag);
      if (!(ag_lu.rcond() > n * kEps)) {
        a.why = fmt::format("A - gamma I is singular for gamma = {:.3g}", gamma);
        return false;
      }
      const MatN Ag_inv_G = ag_lu.solve(Gk);
      const MatN W = Ag.transpose() + Hk * Ag_inv_G;
      const Eigen::PartialPivLU<MatN> wt_lu(W.transpose());
      if (!(wt_lu.rcond() > n * kEps)) {
        a.why = fmt::format("the Cayley transform is singular for gamma = {:.3g}", gamma);
        return false;
      }
      const MatN Q_Ag_inv = Eigen::PartialPivLU<MatN>(Ag.transpose()).solve(Hk).transpose();  // Q A_g^-1 (Q = Q')
      Ak = I + 2 * gamma * wt_lu.solve(I);
      Gk = sym(2 * gamma * wt_lu.solve(Ag_inv_G.transpose()).transpose());
      Hk = sym(2 * gamma * Eigen::PartialPivLU<MatN>(W).solve(Q_Ag_inv));
    }
    return iterate(Ak, Gk, Hk, X, a);
  }

  /// Stage (3) from A_0, G_0, H_0: the LU of W = I + G_k H_k (one per step, for both solves) and
  /// the products go into storage made once for all steps.
  bool iterate(MatN& Ak, MatN& Gk, MatN& Hk, MatN& X, Attempt& a) const {
    Eigen::PartialPivLU<MatN> w_lu(n);
    MatN W(n, n), V1(n, n), V2(n, n), T(n, n), step(n, n);
    for (int k = 0; k < kMaxDoublings; ++k) {
      a.doublings = k + 1;
      W.noalias() = Gk * Hk;
      W.diagonal().array() += 1.0;
      w_lu.compute(W);
      // The rcond estimate, not the cheaper spread of the LU's pivots: with the pivots alone the
      // doubling runs on through CAREX 2.7 at eps >= 1e8 (nearly uncontrollable, refused by QZ's
      // PBH test and by SB02OD) and returns an X of rcond 1e-17 ... 1e-20.
      if (!(w_lu.rcond() > n * kEps)) {
        a.why = fmt::format("I + G_k H_k is singular at doubling {} (rcond = {:.3g})", k, w_lu.rcond());
        return false;
      }
      V1 = w_lu.solve(Ak);  // W^-1 A_k
      // H_{k+1} - H_k = A_k' H_k W^-1 A_k, symmetric up to rounding (H_k W^-1 = W^-T H_k).
      T.noalias() = Hk * V1;
      step.noalias() = Ak.transpose() * T;
      Hk += 0.5 * (step + step.transpose());
      // The norm, not only the entries: an iterate near 1e160 (an unstabilizable or boundary
      // mode) overflows the norm, and inf <= inf would pass the convergence test below.
      const double h_norm = Hk.norm();
      if (!std::isfinite(h_norm)) {
        a.why = fmt::format("the iteration diverged at doubling {} (no stabilizing solution)", k);
        return false;
      }
      if (step.norm() <= kStepTolerance * h_norm) {  // G_k and A_k are not needed any more: no update
        X = Hk;
        return true;
      }
      V2 = w_lu.solve(Gk);  // W^-1 G_k
      T.noalias() = Ak * V2;
      step.noalias() = T * Ak.transpose();
      Gk += 0.5 * (step + step.transpose());
      T.noalias() = Ak * V1;
      Ak.swap(T);
    }
    a.why = fmt::format("no convergence in {} doublings", kMaxDoublings);
    return false;
  }

  Attempt run() const {
    Attempt a;
    MatN X;
    if (!doubling(X, a)) return a;
    MatMN K;
    MatN F;
    double relative = 0;
    if (!evaluate(X, K, F, relative)) {
      a.failure = RiccatiFailure::kSingularClosedLoopR;
      a.why = "R + B'XB is singular at the doubling solution";
      return a;
    }
    for (int step = 0; step < kNewtonSteps && relative > kPolishedResidual; ++step) {
      MatN D;
      if (!correction(A - B * K, F, D)) break;
      const MatN X1 = sym(X + D);
      MatMN K1;
      MatN F1;
      double relative1 = 0;
      if (!evaluate(X1, K1, F1, relative1) || !(relative1 < relative)) break;
      X = X1;
      K = K1;
      F = F1;
      relative = relative1;
    }
    const MatN Ac = A - B * K;
    const typename Eigen::EigenSolver<MatN>::EigenvalueType eig = Eigen::EigenSolver<MatN>(Ac, false).eigenvalues();
    const double margin = std::sqrt(kEps);
    for (Eigen::Index i = 0; i < eig.size(); ++i) {
      const std::complex<double> l = eig(i);
      const bool stable =
          eq == Equation::kDiscrete ? std::abs(l) < 1.0 - margin : l.real() < -margin * std::max(1.0, std::abs(l));
      if (!stable) {
        a.why = fmt::format("closed-loop eigenvalue {:.6g}{:+.6g}i is not strictly stable", l.real(), l.imag());
        return a;
      }
    }
    const double sigma = Q.cwiseAbs().colwise().sum().maxCoeff() + R.cwiseAbs().colwise().sum().maxCoeff() +
                         S.cwiseAbs().colwise().sum().maxCoeff();
    const auto lambda =
        Eigen::SelfAdjointEigenSolver<MatN>(X / (sigma > 0.0 ? sigma : 1.0), Eigen::EigenvaluesOnly).eigenvalues();
    const double lo = lambda.cwiseAbs().minCoeff(), hi = lambda.cwiseAbs().maxCoeff();
    a.ok = true;
    a.solution.X = X;
    a.solution.K = K;
    a.solution.closed_loop_eigenvalues = eig;
    a.solution.relative_residual = relative;
    a.solution.rcond = std::sqrt(1.0 + lo * lo) / std::sqrt(1.0 + hi * hi);
    a.solution.method = RiccatiMethod::kDoubling;
    return a;
  }
};

// Problems up to this size run on stack storage (dynamic sizes, fixed maximum: the matrices
// need no heap).
constexpr int kMaxStackSize = 20;

// Instantiated once, in riccati_fixed.cpp.
extern template struct Kernel<2, 1>;
extern template struct Kernel<5, 1>;
extern template struct Kernel<Eigen::Dynamic, Eigen::Dynamic, kMaxStackSize, kMaxStackSize>;

/// The kernel on validated data (shapes, finiteness, Q and R symmetric, R > 0 checked by the
/// caller), fixed-size when N, M are, with stack storage when MaxN, MaxM are.
template <int N, int M, int MaxN = N, int MaxM = M>
Attempt solve(Equation eq, const Mat<N, N, MaxN, MaxN>& A, const Mat<N, M, MaxN, MaxM>& B,
              const Mat<N, N, MaxN, MaxN>& Q, const Mat<M, M, MaxM, MaxM>& R, const Mat<N, M, MaxN, MaxM>& S) {
  return Kernel<N, M, MaxN, MaxM>(eq, A, B, Q, R, S).run();
}

/// Dispatch of validated dynamic-size data: the fixed-size kernel for (n, m) = (2, 1), (5, 1),
/// the stack-storage one for n, m <= kMaxStackSize, else the dynamic one (riccati_fixed.cpp).
Attempt solve_any_size(Equation eq, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                       const Eigen::MatrixXd& R, const Eigen::MatrixXd& S);

}  // namespace sdtk::doubling
