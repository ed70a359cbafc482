#include "sdtk/discretize/lqrd.h"

#include <fmt/format.h>

#include "sdtk/discretize/c2d.h"
#include "sdtk/model/error.h"

namespace sdtk {

RiccatiSolution dlqr_zoh(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                         const LqrWeights& weights, double Ts) {
  if (!(Ts > 0.0)) throw InputError(fmt::format("dlqr_zoh: Ts = {} s must be positive", Ts));
  const auto [Ad, Bd] = zoh_matrices(A, B, Ts);
  return dlqr(Ad, Bd, weights);
}

LqrdDesign lqrd(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                const LqrWeights& weights, double Ts) {
  LqrdDesign d;
  d.sampled = van_loan_cost(A, B, weights.Q, weights.R, weights.N, Ts);
  d.riccati = dlqr(d.sampled.Ad, d.sampled.Bd, {d.sampled.Qd, d.sampled.Rd, d.sampled.Nd});
  return d;
}

KalmdDesign kalmd(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& C,
                  const NoiseModel& noise, double Ts) {
  if (noise.Nn.size() != 0 && noise.Nn.cwiseAbs().maxCoeff() > 0.0)
    throw InputError("kalmd: a cross intensity Nn between process and measurement noise is not supported");
  if (C.cols() != A.rows() || noise.Rn.rows() != C.rows() || noise.Rn.cols() != C.rows())
    throw InputError(fmt::format("kalmd: C is {}x{} and Rn {}x{} for {} states", C.rows(), C.cols(), noise.Rn.rows(),
                                 noise.Rn.cols(), A.rows()));
  const auto sampled = van_loan_noise(A, noise.G, noise.Qn, Ts);
  KalmdDesign d{sampled.Ad, sampled.Qd, noise.Rn / Ts, {}};
  const auto n = A.rows();
  d.gain = dlqe(d.Ad, C, {Eigen::MatrixXd::Identity(n, n), d.Qd, d.Rd, {}});
  return d;
}

GeneralizedPlant zoh_generalized_plant(const GeneralizedPlant& plant, double Ts) {
  plant.validate("generalized plant");
  return GeneralizedPlant::from_state_space(c2d(plant.as_state_space(), Ts, C2dMethod::kZoh), plant.disturbances(),
                                            plant.performance_outputs());
}

H2Design discrete_h2(const GeneralizedPlant& plant, double Ts) {
  return h2_synthesis(zoh_generalized_plant(plant, Ts));
}

}  // namespace sdtk
