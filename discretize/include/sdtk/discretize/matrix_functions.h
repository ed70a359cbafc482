#pragma once
// The matrix exponential and logarithm behind the exact discretizations here (ZOH, FOH,
// impulse, Van Loan, the hybrid H2 integral, d2c zoh).
#include <Eigen/Dense>

namespace sdtk {

/// e^M for a square M, by Eigen's scaling and squaring with Pade approximants ([Higham2005],
/// unsupported/Eigen/MatrixFunctions). A compiled function rather than the template at each
/// call: the template costs about 20 s of compile time in every translation unit that uses it.
/// Throws InputError unless M is square; a non-finite entry gives a non-finite result.
Eigen::MatrixXd matrix_exponential(const Eigen::Ref<const Eigen::MatrixXd>& M);

/// The principal logarithm of a square M without eigenvalues on the closed negative real axis
/// (inverse scaling and squaring, Eigen's MatrixLogarithm). The caller checks the spectrum;
/// throws InputError unless M is square.
Eigen::MatrixXd matrix_logarithm(const Eigen::Ref<const Eigen::MatrixXd>& M);

}  // namespace sdtk
