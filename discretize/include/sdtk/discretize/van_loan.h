#pragma once
// Sampled quadratic costs and noise covariances by Van Loan's block exponential [VanLoan1978].
#include <Eigen/Dense>

namespace sdtk {

/// The continuous cost  int_0^Ts [x; u]' [[Q N],[N' R]] [x; u] dt  over one sample of a
/// ZOH input, written in the sampled state and input as
///   x[k]' Qd x[k] + 2 x[k]' Nd u[k] + u[k]' Rd u[k],
/// with the ZOH plant x[k+1] = Ad x[k] + Bd u[k] from the same exponential.
struct SampledCost {
  Eigen::MatrixXd Ad, Bd;  ///< ZOH plant
  Eigen::MatrixXd Qd;      ///< n x n, symmetric
  Eigen::MatrixXd Rd;      ///< m x m, symmetric
  Eigen::MatrixXd Nd;      ///< n x m cross term
};

/// Computes SampledCost from one exponential of the 2(n+m) block matrix
/// [[-F', W],[0, F]] h with F = [[A B],[0 0]], W = [[Q N],[N' R]], h = Ts / 2^k the
/// largest with ||F||_1 h <= 1 (k doublings of the integral then reach Ts; k = 0 unless
/// the plant is stiff at this Ts). Empty N means 0.
/// Requires A n x n, B n x m, Q n x n, R m x m, N n x m, all finite, Ts > 0 (s); throws
/// InputError naming the argument otherwise. Q and R are symmetrized.
SampledCost van_loan_cost(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                          const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                          const Eigen::Ref<const Eigen::MatrixXd>& N, double Ts);

/// Covariance of the sampled process noise of x' = A x + G w with white w of intensity
/// Qn:  Qd = int_0^Ts e^{A s} G Qn G' e^{A' s} ds  (symmetric), and Ad = e^{A Ts}, from one
/// exponential of [[-A, G Qn G'],[0, A']] h, h as in van_loan_cost. Requires matching
/// sizes, finite data, Ts > 0.
struct SampledNoise {
  Eigen::MatrixXd Ad, Qd;
};
SampledNoise van_loan_noise(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& G,
                            const Eigen::Ref<const Eigen::MatrixXd>& Qn, double Ts);

}  // namespace sdtk
