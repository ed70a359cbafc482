#pragma once
// The matrix exponential behind every exact discretization here (ZOH, FOH, impulse, Van Loan,
// the hybrid H2 integral).
#include <Eigen/Dense>

namespace sdtk {

/// e^M for a square M, by Eigen's scaling and squaring with Pade approximants (Higham 2005,
/// unsupported/Eigen/MatrixFunctions). One compiled function rather than the template at each
/// call: the template costs about 20 s of compile time in every translation unit that uses it.
/// Throws InputError unless M is square; a non-finite entry gives a non-finite result.
Eigen::MatrixXd matrix_exponential(const Eigen::Ref<const Eigen::MatrixXd>& M);

}  // namespace sdtk
