#pragma once
// Linear-quadratic regulators [Thesis, ch. 4]: the state feedback u = -K x minimizing
//   continuous  J = int_0^inf (x'Q x + u'R u + 2 x'N u) dt
//   discrete    J = sum_k     (x'Q x + u'R u + 2 x'N u)
// through the stabilizing solution X of the CARE / DARE (riccati.h, with S = N). The result
// is the RiccatiSolution itself: K, X (MATLAB's S or P), the closed-loop eigenvalues of
// A - B K, the relative residual and the condition estimate rcond.
#include <Eigen/Dense>

#include "sdtk/model/state_space.h"
#include "sdtk/synthesis/riccati.h"

namespace sdtk {

/// The weights of J above; an empty N means 0.
struct LqrWeights {
  Eigen::MatrixXd Q;  ///< n x n, symmetric, Q - N R^-1 N' >= 0
  Eigen::MatrixXd R;  ///< m x m, symmetric positive definite (continuous)
  Eigen::MatrixXd N;  ///< n x m cross weight
};

/// Output weighting of section 4.2 [Thesis]: Q = C'C, R = rho I_inputs, N = 0.
/// Throws InputError unless rho > 0 and finite, inputs >= 1 and C is finite.
LqrWeights output_weights(const Eigen::Ref<const Eigen::MatrixXd>& C, int inputs, double rho);

/// Bryson's rule: Q = diag(1 / x_max^2), R = diag(1 / u_max^2), N = 0, from the largest
/// acceptable value of each state and input (in their units). An infinite x_max leaves that
/// state unweighted. Throws InputError naming the entry unless each value is > 0 (u_max
/// also finite).
LqrWeights bryson_weights(const Eigen::Ref<const Eigen::VectorXd>& x_max,
                          const Eigen::Ref<const Eigen::VectorXd>& u_max);

/// Continuous LQR: care(A, B, Q, R, N). Throws RiccatiError (riccati.h) when a
/// precondition fails (shapes, R not positive definite, not stabilizable, ...).
RiccatiSolution lqr(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                    const LqrWeights& weights);

/// Discrete LQR: dare(A, B, Q, R, N), K = (R + B'XB)^-1 (B'XA + N'). R may be singular
/// as long as R + B'XB is not. Throws RiccatiError.
RiccatiSolution dlqr(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                     const LqrWeights& weights);

/// lqr or dlqr on the system's A and B, chosen by sys.Ts (0: continuous).
RiccatiSolution lqr(const StateSpace& sys, const LqrWeights& weights);

}  // namespace sdtk
