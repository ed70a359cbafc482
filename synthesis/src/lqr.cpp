#include "sdtk/synthesis/lqr.h"

#include <cmath>
#include <fmt/format.h>

#include "sdtk/model/error.h"

namespace sdtk {

LqrWeights output_weights(const Eigen::Ref<const Eigen::MatrixXd>& C, int inputs, double rho) {
  if (!(rho > 0.0) || !std::isfinite(rho))
    throw InputError(fmt::format("output weights: rho = {} must be finite and > 0", rho));
  if (inputs < 1) throw InputError(fmt::format("output weights: {} inputs, need at least 1", inputs));
  if (!C.allFinite()) throw InputError("output weights: C has a non-finite entry");
  LqrWeights w;
  w.Q = C.transpose() * C;
  w.R = rho * Eigen::MatrixXd::Identity(inputs, inputs);
  return w;
}

LqrWeights bryson_weights(const Eigen::Ref<const Eigen::VectorXd>& x_max,
                          const Eigen::Ref<const Eigen::VectorXd>& u_max) {
  for (Eigen::Index i = 0; i < x_max.size(); ++i) {
    if (!(x_max(i) > 0.0)) throw InputError(fmt::format("Bryson's rule: x_max[{}] = {} must be > 0", i + 1, x_max(i)));
  }
  for (Eigen::Index i = 0; i < u_max.size(); ++i) {
    if (!(u_max(i) > 0.0) || !std::isfinite(u_max(i)))
      throw InputError(fmt::format("Bryson's rule: u_max[{}] = {} must be finite and > 0", i + 1, u_max(i)));
  }
  LqrWeights w;
  // 1 / inf^2 = 0: an unbounded state is simply not penalized.
  w.Q = x_max.array().square().inverse().matrix().asDiagonal();
  w.R = u_max.array().square().inverse().matrix().asDiagonal();
  return w;
}

RiccatiSolution lqr(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                    const LqrWeights& weights) {
  return care(A, B, weights.Q, weights.R, weights.N);
}

RiccatiSolution dlqr(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                     const LqrWeights& weights) {
  return dare(A, B, weights.Q, weights.R, weights.N);
}

RiccatiSolution lqr(const StateSpace& sys, const LqrWeights& weights) {
  sys.validate("plant");
  return sys.is_discrete() ? dlqr(sys.A, sys.B, weights) : lqr(sys.A, sys.B, weights);
}

}  // namespace sdtk
