#pragma once
// Direct discrete designs on the sampled plant, as opposed to emulating a continuous
// design: dlqr on the ZOH plant with discrete weights, lqrd (the continuous cost sampled by
// Van Loan's method, so that the discrete optimum is the exact optimum of the continuous
// cost over piecewise-constant inputs), kalmd, and discrete H2 on the sampled generalized
// plant.
#include <Eigen/Dense>

#include "sdtk/discretize/van_loan.h"
#include "sdtk/model/state_space.h"
#include "sdtk/synthesis/h2.h"
#include "sdtk/synthesis/kalman.h"
#include "sdtk/synthesis/lqr.h"

namespace sdtk {

/// dlqr(Ad, Bd, weights) on the ZOH plant of the continuous (A, B) with period Ts (s): the
/// weights are taken as discrete, J = sum x'Qx + u'Ru + 2x'Nu. Throws InputError for bad
/// sizes or Ts, RiccatiError when the DARE fails.
RiccatiSolution dlqr_zoh(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                         const LqrWeights& weights, double Ts);

/// lqrd (MATLAB): the gain u[k] = -K x[k] minimizing the continuous cost
/// int_0^inf x'Qx + u'Ru + 2x'Nu dt under ZOH with period Ts, i.e. dlqr(Ad, Bd, {Qd, Rd, Nd}).
/// riccati.X is the cost matrix: the optimal continuous cost from x0 is x0' X x0.
struct LqrdDesign {
  SampledCost sampled;      ///< Ad, Bd, Qd, Rd, Nd
  RiccatiSolution riccati;  ///< K, X, closed-loop eigenvalues (of Ad - Bd K), residual
};
/// Throws InputError for bad sizes or Ts, RiccatiError when the DARE fails (e.g. (Ad, Bd)
/// not stabilizable at this Ts: pathological sampling).
LqrdDesign lqrd(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                const LqrWeights& weights, double Ts);

/// kalmd (MATLAB): the discrete Kalman gains for x' = A x + B u + G w, y = C x + v sampled
/// every Ts s (ZOH input), with white w, v of intensities Qn, Rn: the process noise
/// covariance sampled by Van Loan, Qd = int_0^Ts e^{As} G Qn G' e^{A's} ds, and Rd = Rn/Ts
/// (v averaged by an anti-aliasing filter over one sample). noise.Nn must be empty.
struct KalmdDesign {
  Eigen::MatrixXd Ad, Qd, Rd;
  DiscreteKalmanGain gain;  ///< L (predictor), M (current), P, Z: dlqe(Ad, C, {I, Qd, Rd})
};
/// Throws InputError for bad sizes, Ts or a cross intensity, RiccatiError from dlqe.
KalmdDesign kalmd(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& C,
                  const NoiseModel& noise, double Ts);

/// The generalized plant sampled with ZOH on all its inputs [w; u] (w held over a sample
/// like u) with period Ts: as_state_space, c2d zoh, from_state_space. Throws InputError for
/// a discrete plant or bad Ts.
GeneralizedPlant zoh_generalized_plant(const GeneralizedPlant& plant, double Ts);

/// Discrete H2 design on zoh_generalized_plant(plant, Ts): h2_synthesis of the sampled
/// plant (controller Ts = Ts). Throws what h2_synthesis throws.
H2Design discrete_h2(const GeneralizedPlant& plant, double Ts);

}  // namespace sdtk
