#pragma once
// The structured doubling kernel behind riccati_doubling.h and the default path of care / dare
// (private to synthesis/src). One template for fixed-size (N, M known: stack storage, no heap
// allocation until the result is copied out) and dynamic-size (Eigen::Dynamic) data.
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

template <int N, int M>
struct Kernel {
  using MatN = Eigen::Matrix<double, N, N>;
  using MatNM = Eigen::Matrix<double, N, M>;
  using MatMN = Eigen::Matrix<double, M, N>;
  using MatM = Eigen::Matrix<double, M, M>;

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
    for (int j = 0; j < kMaxSmith; ++j) {
      const MatN increment = T.transpose() * D * T;
      D += increment;
      if (!(increment.norm() > 1e-8 * D.norm())) break;
      T = (T * T).eval();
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
    for (int k = 0; k < kMaxDoublings; ++k) {
      a.doublings = k + 1;
      const Eigen::PartialPivLU<MatN> w_lu(I + Gk * Hk);
      // The rcond estimate, not the cheaper spread of the LU's pivots: with the pivots alone the
      // doubling runs on through CAREX 2.7 at eps >= 1e8 (nearly uncontrollable, refused by QZ's
      // PBH test and by SB02OD) and returns an X of rcond 1e-17 ... 1e-20.
      if (!(w_lu.rcond() > n * kEps)) {
        a.why = fmt::format("I + G_k H_k is singular at doubling {} (rcond = {:.3g})", k, w_lu.rcond());
        return false;
      }
      const MatN V1 = w_lu.solve(Ak);  // W^-1 A_k
      const MatN H_next = sym(Hk + V1.transpose() * Hk * Ak);
      // The norm, not only the entries: an iterate near 1e160 (an unstabilizable or boundary
      // mode) overflows the norm, and inf <= inf would pass the convergence test below.
      const double h_norm = H_next.norm();
      if (!std::isfinite(h_norm)) {
        a.why = fmt::format("the iteration diverged at doubling {} (no stabilizing solution)", k);
        return false;
      }
      const bool converged = (H_next - Hk).norm() <= kStepTolerance * h_norm;
      Hk = H_next;
      if (converged) {  // G_k and A_k are not needed any more: their update is skipped
        X = Hk;
        return true;
      }
      const MatN V2 = w_lu.solve(Gk);  // W^-1 G_k
      Gk = sym(Gk + Ak * V2 * Ak.transpose());
      Ak = (Ak * V1).eval();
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
    const Eigen::Matrix<std::complex<double>, N, 1> eig = Eigen::EigenSolver<MatN>(Ac, false).eigenvalues();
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

// Instantiated once, in riccati_fixed.cpp.
extern template struct Kernel<2, 1>;
extern template struct Kernel<5, 1>;

/// The kernel on validated data (shapes, finiteness, Q and R symmetric, R > 0 checked by the
/// caller), fixed-size when N, M are.
template <int N, int M>
Attempt solve(Equation eq, const Eigen::Matrix<double, N, N>& A, const Eigen::Matrix<double, N, M>& B,
              const Eigen::Matrix<double, N, N>& Q, const Eigen::Matrix<double, M, M>& R,
              const Eigen::Matrix<double, N, M>& S) {
  return Kernel<N, M>(eq, A, B, Q, R, S).run();
}

/// Dispatch of validated dynamic-size data: the fixed-size kernel for (n, m) = (2, 1), (5, 1),
/// else the dynamic one (riccati_fixed.cpp).
Attempt solve_any_size(Equation eq, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                       const Eigen::MatrixXd& R, const Eigen::MatrixXd& S);

}  // namespace sdtk::doubling
