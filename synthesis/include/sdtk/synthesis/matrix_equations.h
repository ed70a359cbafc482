#pragma once
// Lyapunov, Sylvester and descriptor Lyapunov equations in Octave's conventions (control
// package `lyap`, `dlyap`):
//
//   lyap(A, Q)          A X + X A' + Q = 0        A n x n, Q n x n
//   lyap(A, Q, B)       A X + X B + Q = 0         A n x n, B m x m, Q (and X) n x m  (Sylvester)
//   lyap(A, Q, {}, E)   A X E' + E X A' + Q = 0   E n x n                            (descriptor)
//   dlyap(A, Q)         A X A' - X + Q = 0
//   dlyap(A, Q, B)      A X B - X + Q = 0         (discrete Sylvester / Stein)
//   dlyap(A, Q, {}, E)  A X A' - E X E' + Q = 0   (descriptor)
//
// No stability is required: the solution is computed whenever it is unique. Every form is
// A1 X B1 + A2 X B2 + Q = 0; with the complex generalized Schur forms (LAPACK zgges)
// A1 = U S1 V^H, A2 = U T1 V^H and B1 = W S2 Z^H, B2 = W T2 Z^H it becomes
// S1 Y S2 + T1 Y T2 = -U^H Q Z with Y = V^H X W, solved column by column by triangular
// back substitution (the generalized Bartels-Stewart method, [GardinerLaub1992]). The equation is
// uniquely solvable iff no coefficient d_ij = S2_jj S1_ii + T2_jj T1_ii vanishes, i.e. no
// lambda_i + mu_j = 0 (continuous) or lambda_i mu_j = 1 (discrete) for the eigenvalues of the
// two pencils.
//
// Preconditions (each checked): A square and non-empty, B square and non-empty when given,
// E n x n when given, not both B and E, Q of the size above, all finite (InputError);
// every |d_ij| above 100 max(n, m) eps (||A1|| ||B1|| + ||A2|| ||B2||) (Frobenius norms;
// LyapunovError kNotUnique otherwise); the QZ iteration converges (kSchurFailed).
#include <Eigen/Dense>
#include <string>

#include "sdtk/model/error.h"

namespace sdtk {

enum class LyapunovFailure {
  kNotUnique,    ///< eigenvalues with lambda_i + mu_j = 0 (continuous) or lambda_i mu_j = 1 (discrete)
  kSchurFailed,  ///< the QZ iteration (zgges) did not converge
};

class LyapunovError : public NumericalError {
 public:
  LyapunovError(LyapunovFailure failure, const std::string& message) : NumericalError(message), failure_(failure) {}
  LyapunovFailure failure() const { return failure_; }

 private:
  LyapunovFailure failure_;
};

struct MatrixEquationSolution {
  Eigen::MatrixXd X;  ///< n x n (Lyapunov, descriptor) or n x m (Sylvester)
  /// ||A1 X B1 + A2 X B2 + Q||_F / (||A1 X B1||_F + ||A2 X B2||_F + ||Q||_F).
  double relative_residual = 0;
  /// min |d_ij| / max |d_ij| over the triangular coefficients: near 0 means the equation is
  /// close to one without a unique solution (an eigenvalue indicator, not a bound on the
  /// condition number, which can be worse for non-normal data).
  double rcond = 0;
};

/// The continuous forms above; empty B and E mean "not given". X is symmetric when Q is and
/// B is not given. Throws InputError, LyapunovError.
MatrixEquationSolution lyap(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& Q,
                            const Eigen::Ref<const Eigen::MatrixXd>& B = Eigen::MatrixXd(),
                            const Eigen::Ref<const Eigen::MatrixXd>& E = Eigen::MatrixXd());

/// The discrete forms above; empty B and E mean "not given". Throws InputError, LyapunovError.
MatrixEquationSolution dlyap(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& Q,
                             const Eigen::Ref<const Eigen::MatrixXd>& B = Eigen::MatrixXd(),
                             const Eigen::Ref<const Eigen::MatrixXd>& E = Eigen::MatrixXd());

}  // namespace sdtk
