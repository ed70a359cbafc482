#include "sdtk/synthesis/kalman.h"

#include <fmt/format.h>

#include "sdtk/model/error.h"

namespace sdtk {
namespace {

// The dual Riccati data: the filter equation is the regulator equation of (A', C') with
// weights G Qn G', Rn and cross term G Nn.
struct DualProblem {
  Eigen::MatrixXd Q, S;
};

void require_shape(const char* name, const Eigen::MatrixXd& m, Eigen::Index rows, Eigen::Index cols) {
  if (m.rows() != rows || m.cols() != cols)
    throw InputError(fmt::format("noise model: {} is {}x{}, expected {}x{}", name, m.rows(), m.cols(), rows, cols));
}

DualProblem dual_weights(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& C,
                         const NoiseModel& noise) {
  const auto n = A.rows(), p = C.rows(), q = noise.G.cols();
  if (A.cols() != n || C.cols() != n)
    throw InputError(fmt::format("estimator: A is {}x{} and C is {}x{}", n, A.cols(), p, C.cols()));
  require_shape("G", noise.G, n, q);
  require_shape("Qn", noise.Qn, q, q);
  require_shape("Rn", noise.Rn, p, p);
  if (noise.Nn.size() != 0) require_shape("Nn", noise.Nn, q, p);
  DualProblem d;
  d.Q = noise.G * noise.Qn * noise.G.transpose();
  d.Q = (0.5 * (d.Q + d.Q.transpose())).eval();  // G Qn G' is symmetric only up to rounding
  d.S = noise.Nn.size() == 0 ? Eigen::MatrixXd::Zero(noise.G.rows(), noise.Rn.rows())
                             : Eigen::MatrixXd(noise.G * noise.Nn);
  return d;
}

}  // namespace

KalmanGain lqe(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& C,
               const NoiseModel& noise) {
  const DualProblem d = dual_weights(A, C, noise);
  const RiccatiSolution s = care(A.transpose(), C.transpose(), d.Q, noise.Rn, d.S);
  KalmanGain k;
  k.L = s.K.transpose();
  k.P = s.X;
  k.estimator_eigenvalues = s.closed_loop_eigenvalues;  // eig(A' - C'L') = eig(A - L C)
  k.relative_residual = s.relative_residual;
  k.rcond = s.rcond;
  return k;
}

DiscreteKalmanGain dlqe(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& C,
                        const NoiseModel& noise) {
  const DualProblem d = dual_weights(A, C, noise);
  const RiccatiSolution s = dare(A.transpose(), C.transpose(), d.Q, noise.Rn, d.S);
  DiscreteKalmanGain k;
  k.L = s.K.transpose();
  k.P = s.X;
  const Eigen::MatrixXd innovation = C * s.X * C.transpose() + noise.Rn;
  // M = P C' (C P C' + Rn)^-1, solved rather than inverted; dare has checked nonsingularity.
  k.M = innovation.transpose().lu().solve(C * s.X.transpose()).transpose();
  k.Z = s.X - k.M * innovation * k.M.transpose();
  k.Z = (0.5 * (k.Z + k.Z.transpose())).eval();
  k.estimator_eigenvalues = s.closed_loop_eigenvalues;
  k.relative_residual = s.relative_residual;
  k.rcond = s.rcond;
  return k;
}

}  // namespace sdtk
