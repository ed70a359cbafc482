#pragma once
// Every CAREX (BB01AD) and DAREX (BB02AD) example at the parameter values the generators allow
// (epsilon-like parameters from 1e-12 to 1e12 in decades, the scalable examples up to n = 100),
// each solved by sdtk's care / dare, by SLICOT's SB02OD and by a second method: Newton's method
// with line search (Benner & Byers 1998, "An exact line search method for solving generalized
// continuous-time algebraic Riccati equations"; backtracking for the DARE) started from the QZ
// solution (SB02OD's, or sdtk's QZ path where SB02OD fails), with a stopping rule on the true
// residual. Used by tests/synthesis/test_slicot_sweep.cpp (the rule) and bench/riccati_cases.cpp
// (the table in docs/riccati.md).
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "sdtk/synthesis/lyapunov.h"
#include "sdtk/synthesis/riccati.h"
#include "slicot_routines.h"

namespace sdtk::slicot {

/// One generated example: its label, parameter text and how to generate it.
struct Case {
  std::string name;        ///< "CAREX 2.1"
  std::string parameters;  ///< "eps = 1e-06", "n = 100, r = 1e+06", "default"
  bool continuous;
  std::function<Example()> generate;  ///< throws std::runtime_error when BB0xAD refuses
};

inline std::string decade(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0e", v);
  return buf;
}

inline std::vector<double> decades(int lo, int hi) {
  std::vector<double> v;
  for (int k = lo; k <= hi; ++k) v.push_back(std::pow(10.0, k));
  return v;
}

/// The sweep. `data_dir` holds the SLICOT data files (../shared/data/slicot-benchmark).
inline std::vector<Case> all_cases(const std::string& data_dir) {
  std::vector<Case> cases;
  auto add = [&](bool continuous, int group, int number, std::string parameters, Parameters par) {
    const std::string name =
        std::string(continuous ? "CAREX " : "DAREX ") + std::to_string(group) + "." + std::to_string(number);
    cases.push_back({name, std::move(parameters), continuous, [=] {
                       return in_directory(data_dir, [&] {
                         return continuous ? carex(group, number, par) : darex(group, number, par);
                       });
                     }});
  };
  auto with = [](std::initializer_list<double> dpar, int ipar1 = 0, std::string file = "") {
    Parameters p;
    p.defaults = false;
    std::copy(dpar.begin(), dpar.end(), p.dpar.begin());
    p.ipar1 = ipar1;
    p.file = std::move(file);
    return p;
  };
  // CAREX: parameter-free examples, the epsilon examples in decades, 2.9 in both forms, the
  // scalable ones up to n = 100 with their parameters varied around the defaults.
  for (int k = 1; k <= 6; ++k) add(true, 1, k, "default", {});
  for (int k = 1; k <= 8; ++k) {
    if (k == 5) add(true, 2, k, "eps = 0", with({0.0}));
    for (double eps : decades(-12, 12)) add(true, 2, k, "eps = " + decade(eps), with({eps}));
  }
  add(true, 2, 9, "LQR CARE", with({1.0}, 1));
  add(true, 2, 9, "Kalman filter CARE", with({1.0}, 2));
  for (int l : {5, 10, 20, 50}) add(true, 3, 1, "l = " + std::to_string(l), with({0.0}, l));
  for (int n : {10, 32, 64, 100}) add(true, 3, 2, "n = " + std::to_string(n), with({0.0}, n));
  for (int n : {21, 100})
    for (double r : decades(-6, 6))
      if (std::lround(std::log10(r)) % 3 == 0)
        add(true, 4, 1, "n = " + std::to_string(n) + ", q = 1, r = " + decade(r), with({1.0, r}, n));
  for (int n : {10, 50, 100}) add(true, 4, 2, "n = " + std::to_string(n), with({0.01, 1, 1, 0.2, 0.3, 0.2, 0.3}, n));
  for (double a : {1e-4, 1e-3, 1e-1, 1.0})
    add(true, 4, 2, "n = 50, a = " + decade(a), with({a, 1, 1, 0.2, 0.3, 0.2, 0.3}, 50));
  for (int l : {5, 15, 30, 50}) add(true, 4, 3, "l = " + std::to_string(l), with({4, 4, 1}, l));
  for (double mu : {1e-2, 1e-1, 1e1, 1e2}) add(true, 4, 3, "l = 15, mu = " + decade(mu), with({mu, 4, 1}, 15));
  add(true, 4, 4, "l = 10 (AXL_L10.dat)", with({}, 10, "AXL_L10.dat"));
  add(true, 4, 4, "l = 30 (AXL_L30.dat)", with({}, 30, "AXL_L30.dat"));
  // DAREX: parameter-free examples, 2.1 (R), 2.2-2.4 (epsilon) in decades, 2.5 at its
  // defaults, 4.1 (R) at n up to 100.
  for (int k = 1; k <= 13; ++k) add(false, 1, k, "default", {});
  for (double r : decades(-12, 12)) add(false, 2, 1, "r = " + decade(r), with({r}));
  for (int k = 2; k <= 4; ++k)
    for (double eps : decades(-12, 12)) add(false, 2, k, "eps = " + decade(eps), with({eps}));
  add(false, 2, 5, "default", {});
  for (int n : {10, 50, 100})
    for (double r : {1e-6, 1.0, 1e6}) add(false, 4, 1, "n = " + std::to_string(n) + ", r = " + decade(r), with({r}, n));
  return cases;
}

/// The outcome of one solver on one example.
struct Outcome {
  std::optional<double> residual;  ///< relative residual of a stabilizing X
  double rcond = 0;
  std::string note;  ///< why there is no solution
};

inline double relative_residual(const Example& e, bool continuous, const Eigen::MatrixXd& X) {
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(e.A.rows(), e.A.rows());
  return continuous ? care_relative_residual(e.A, e.B, e.Q, e.R, e.S, I, X)
                    : dare_relative_residual(e.A, e.B, e.Q, e.R, e.S, I, X);
}

/// The gain of X, empty when it cannot be formed.
inline Eigen::MatrixXd gain(const Example& e, bool continuous, const Eigen::MatrixXd& X) {
  if (continuous) return e.R.llt().solve(e.B.transpose() * X + e.S.transpose());
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(e.R + e.B.transpose() * X * e.B);
  if (!(lu.rcond() > 1e-15)) return {};
  return lu.solve(e.B.transpose() * X * e.A + e.S.transpose());
}

/// False when X cannot be the stabilizing solution by its sign: with R > 0 and
/// Q - S R^-1 S' >= 0 the stabilizing X is >= 0 (the Gramian of the closed loop driven by that
/// weight), so an X with an eigenvalue below -sqrt(eps) ||X|| is another solution of the
/// equation whose closed loop is stable only by rounding (SB02OD's X for CAREX 2.8 at
/// eps = 1e-8 and 1e-9: eigenvalues -0.016 and -290, closed-loop eigenvalues 1e-16 from the axis).
inline bool sign_admissible(const Example& e, const Eigen::MatrixXd& X) {
  const Eigen::LLT<Eigen::MatrixXd> llt(e.R);
  if (llt.info() != Eigen::Success) return true;
  const Eigen::MatrixXd W = e.Q - e.S * llt.solve(e.S.transpose());
  const Eigen::MatrixXd Ws = 0.5 * (W + W.transpose());
  const double eps = std::numeric_limits<double>::epsilon();
  if (Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Ws, Eigen::EigenvaluesOnly).eigenvalues()(0) <
      -1e3 * eps * std::max(1.0, Ws.norm()))
    return true;
  const Eigen::MatrixXd Xs = 0.5 * (X + X.transpose());
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Xs, Eigen::EigenvaluesOnly).eigenvalues()(0) >=
         -std::sqrt(eps) * Xs.norm();
}

/// X counts when it is finite, its gain stabilizes the closed loop (computed here, not taken
/// from the solver) and its sign admits it (sign_admissible).
inline bool stabilizing(const Example& e, bool continuous, const Eigen::MatrixXd& X) {
  if (!X.allFinite() || !sign_admissible(e, X)) return false;
  const Eigen::MatrixXd K = gain(e, continuous, X);
  if (K.size() == 0 || !K.allFinite()) return false;
  const Eigen::VectorXcd eig = Eigen::EigenSolver<Eigen::MatrixXd>(e.A - e.B * K, false).eigenvalues();
  return continuous ? eig.real().maxCoeff() < 0.0 : eig.cwiseAbs().maxCoeff() < 1.0;
}

inline Outcome judge(const Example& e, bool continuous, const Eigen::MatrixXd& X, double rcond) {
  if (!stabilizing(e, continuous, X)) return {std::nullopt, rcond, "not stabilizing"};
  const double r = relative_residual(e, continuous, X);
  if (!std::isfinite(r)) return {std::nullopt, rcond, "non-finite residual"};
  return {r, rcond, ""};
}

/// Newton's method with line search from X0 (see the file comment): at most 20 steps, stopping
/// when a step lowers ||F||_F by less than 10 %. Returns the best iterate.
inline Eigen::MatrixXd newton_line_search(const Example& e, bool continuous, Eigen::MatrixXd X) {
  using Eigen::MatrixXd;
  const MatrixXd I = MatrixXd::Identity(e.A.rows(), e.A.rows());
  auto residual = [&](const MatrixXd& Y) {
    return continuous ? care_residual(e.A, e.B, e.Q, e.R, e.S, I, Y) : dare_residual(e.A, e.B, e.Q, e.R, e.S, I, Y);
  };
  MatrixXd F = residual(X);
  for (int step = 0; step < 20; ++step) {
    const MatrixXd K = gain(e, continuous, X);
    if (K.size() == 0) break;
    const MatrixXd Ac = e.A - e.B * K;
    MatrixXd N;
    try {
      N = continuous ? lyapunov(Ac.transpose(), F) : discrete_lyapunov(Ac.transpose(), F);
    } catch (const Error&) {
      break;
    }
    double t = 1.0;
    if (continuous) {
      // F(X + tN) = (1 - t) F - t^2 N G N (G = B R^-1 B'): minimize the quartic on [0, 2].
      const MatrixXd V = N * e.B * e.R.llt().solve(e.B.transpose()) * N;
      const double a = F.squaredNorm(), b = (F.array() * V.array()).sum(), c = V.squaredNorm();
      double best = a;
      for (int k = 1; k <= 2000; ++k) {
        const double s = k / 1000.0;
        const double f = (1 - s) * (1 - s) * a - 2 * (1 - s) * s * s * b + s * s * s * s * c;
        if (f < best) best = f, t = s;
      }
    }
    MatrixXd X1, F1;
    for (int halving = 0; halving < 30; ++halving, t *= 0.5) {
      X1 = 0.5 * (X + t * N + (X + t * N).transpose());
      try {
        F1 = residual(X1);
      } catch (const Error&) {
        continue;
      }
      if (F1.norm() < F.norm()) break;
    }
    if (F1.size() == 0 || !(F1.norm() < 0.9 * F.norm())) {
      if (F1.size() > 0 && F1.norm() < F.norm()) X = X1;
      break;
    }
    X = X1;
    F = F1;
  }
  return X;
}

struct CaseResult {
  std::string generator_error;  ///< BB0xAD refused the parameters (then nothing else is set)
  int n = 0, m = 0;
  Outcome ours, sb02od, second;
  RiccatiMethod method = RiccatiMethod::kSchur;
  std::optional<RiccatiFailure> refusal;  ///< ours threw
};

inline CaseResult run_case(const Case& c) {
  CaseResult r;
  Example e;
  try {
    e = c.generate();
  } catch (const std::runtime_error& err) {
    r.generator_error = err.what();
    return r;
  }
  r.n = static_cast<int>(e.A.rows());
  r.m = static_cast<int>(e.B.cols());
  try {
    const RiccatiSolution s = c.continuous ? care(e.A, e.B, e.Q, e.R, e.S) : dare(e.A, e.B, e.Q, e.R, e.S);
    r.ours = judge(e, c.continuous, s.X, s.rcond);
    r.method = s.method;
  } catch (const RiccatiError& err) {
    r.refusal = err.failure();
    r.ours.note = to_string(err.failure());
  }
  Sb02od sb02od;
  const Sb02odResult ref = sb02od(c.continuous ? 'C' : 'D', e.A, e.B, e.Q, e.R, e.S);
  std::optional<Eigen::MatrixXd> start;
  if (ref.info == 0) {
    r.sb02od = judge(e, c.continuous, ref.X, ref.rcond);
    start = ref.X;
  } else {
    r.sb02od.note = "info " + std::to_string(ref.info);
    try {
      const RiccatiOptions qz{.method = RiccatiMethod::kSchur};
      start = c.continuous ? care(e.A, e.B, e.Q, e.R, e.S, Eigen::MatrixXd(), qz).X
                           : dare(e.A, e.B, e.Q, e.R, e.S, Eigen::MatrixXd(), qz).X;
    } catch (const RiccatiError& err) {
      r.second.note = std::string("no QZ start: ") + to_string(err.failure());
    }
  }
  if (start && start->allFinite()) r.second = judge(e, c.continuous, newton_line_search(e, c.continuous, *start), 0);
  return r;
}

/// The rule of issue 12: where SB02OD or the second method reaches a stabilizing X, ours is
/// stabilizing with a relative residual at most 10x the better one (floor 1e-15, the level of
/// rounding); ours may refuse (typed error) only where no method reaches 1e-10; a solution of
/// ours where the others fail must itself be below 1e-10. Empty when the case passes.
inline std::string rule_violation(const CaseResult& r) {
  if (!r.generator_error.empty()) return "";
  std::optional<double> best;
  for (const Outcome* o : {&r.sb02od, &r.second})
    if (o->residual) best = best ? std::min(*best, *o->residual) : *o->residual;
  if (r.ours.residual) {
    if (best && *r.ours.residual > 10.0 * std::max(*best, 1e-15)) return "residual above 10x the better reference";
    if (*r.ours.residual > 1e-10) return "residual above 1e-10";
    return "";
  }
  if (!r.refusal) return "no solution and no typed refusal (" + r.ours.note + ")";
  if (best && *best <= 1e-10) return "refused although a reference reaches 1e-10";
  return "";
}

}  // namespace sdtk::slicot
