#pragma once
// Lyapunov equations and H2 norms.
//   continuous: A X + X A' + Q = 0        discrete: A X A' - X + Q = 0
// Solved by Bartels-Stewart [BartelsStewart1972] on the real Schur form (LAPACK). Preconditions: A square, Q
// symmetric of the same order, finite; the equation must be uniquely solvable
// (no lambda_i + lambda_j = 0, resp. lambda_i lambda_j = 1); otherwise NumericalError.
#include <Eigen/Dense>

#include "sdtk/model/state_space.h"

namespace sdtk {

Eigen::MatrixXd lyapunov(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& Q);
Eigen::MatrixXd discrete_lyapunov(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                  const Eigen::Ref<const Eigen::MatrixXd>& Q);

/// H2 norm of a continuous (Ts = 0) or discrete system, from the controllability Gramian.
/// Infinite (std::numeric_limits<double>::infinity()) when the system is unstable or, in
/// continuous time, D != 0; `reason` (if given) then says which.
double h2_norm(const StateSpace& sys, std::string* reason = nullptr);

}  // namespace sdtk
