#pragma once
// Steady-state Kalman gains (the estimator dual of lqr.h) for
//   x' = A x + B u + G w  (or x[k+1] = ...),   y = C x + D u + v,
// with white noises of intensities (covariances) E[w w'] = Qn, E[v v'] = Rn, E[w v'] = Nn.
// Each gain comes from the dual Riccati equation with A', C', G Qn G', Rn, S = G Nn; the
// residual and rcond reported are those of that equation. Gains follow MATLAB's sign
// convention: the innovation is y - C x_hat - D u.
#include <Eigen/Dense>

#include "sdtk/synthesis/riccati.h"

namespace sdtk {

/// Noise model of the estimator; an empty Nn means 0.
struct NoiseModel {
  Eigen::MatrixXd G;   ///< n x q, where the process noise enters
  Eigen::MatrixXd Qn;  ///< q x q process noise intensity, symmetric >= 0
  Eigen::MatrixXd Rn;  ///< p x p measurement noise intensity, symmetric > 0
  Eigen::MatrixXd Nn;  ///< q x p cross intensity
};

/// Continuous Kalman filter x_hat' = A x_hat + B u + L (y - C x_hat - D u) (MATLAB lqe).
struct KalmanGain {
  Eigen::MatrixXd L;                       ///< n x p, L = (P C' + G Nn) Rn^-1
  Eigen::MatrixXd P;                       ///< steady-state error covariance, the stabilizing CARE solution
  Eigen::VectorXcd estimator_eigenvalues;  ///< eigenvalues of A - L C
  double relative_residual = 0;
  double rcond = 0;
};

/// Discrete Kalman filter in both forms (MATLAB kalman / dlqe):
///   predictor  x[k+1|k] = A x[k|k-1] + B u[k] + L (y[k] - C x[k|k-1] - D u[k])
///   current    x[k|k]   = x[k|k-1] + M (y[k] - C x[k|k-1] - D u[k])
struct DiscreteKalmanGain {
  Eigen::MatrixXd L;                       ///< predictor gain (A P C' + G Nn)(C P C' + Rn)^-1
  Eigen::MatrixXd M;                       ///< innovation gain P C' (C P C' + Rn)^-1 of the current estimator
  Eigen::MatrixXd P;                       ///< a priori error covariance of x[k|k-1] (the DARE solution)
  Eigen::MatrixXd Z;                       ///< a posteriori error covariance of x[k|k], P - M (C P C' + Rn) M'
  Eigen::VectorXcd estimator_eigenvalues;  ///< eigenvalues of A - L C
  double relative_residual = 0;
  double rcond = 0;
};

/// Continuous steady-state Kalman gain. Requires Rn > 0, (C, A) detectable and (A, G Qn^1/2)
/// without uncontrollable modes on the imaginary axis; throws RiccatiError otherwise.
KalmanGain lqe(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& C,
               const NoiseModel& noise);

/// Discrete steady-state Kalman gains; the same preconditions with the unit circle, except
/// that Rn may be singular when C P C' + Rn is not. Throws RiccatiError.
DiscreteKalmanGain dlqe(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& C,
                        const NoiseModel& noise);

}  // namespace sdtk
