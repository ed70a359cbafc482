#pragma once
// The algebra of a sampled-data loop: a continuous plant driven through a zero-order hold,
// a discrete controller running at Ts, optionally one sample of computation delay (u[k],
// computed from y(t_k), is applied at t_{k+1}). Everything here is exact for the linear
// loop: poles, the continuous-time quadratic cost of the hybrid response ([VanLoan1978] over
// one period, then a discrete Lyapunov sum) and the H2 norm of the hybrid loop
// ([ChenFrancis1995]); no simulation.
//
// Plant: the GeneralizedPlant x' = A x + B1 w + B2 u, z = C1 x + D12 u, y = C2 x + D21 w
// (D22 = 0). The controller xk[k+1] = Ak xk + Bk y[k], u[k] = Ck xk + Dk y[k] has Ts > 0.
#include <Eigen/Dense>
#include <functional>
#include <optional>

#include "sdtk/model/error.h"
#include "sdtk/model/state_space.h"

namespace sdtk {

/// Running cost x'Q x + 2 x'N u + u'R u of a continuous plant (N empty means 0).
struct QuadraticCost {
  Eigen::MatrixXd Q, R, N;
};

/// The loop seen at the sample instants t_k = k Ts. The loop state is
/// xi[k] = [x(t_k); xk[k]] or, with the computation delay, [x(t_k); xk[k]; u[k-1]].
struct SampledLoop {
  Eigen::MatrixXd Phi;   ///< xi[k+1] = Phi xi[k]
  Eigen::MatrixXd hold;  ///< [x(t_k); u held on [t_k, t_k + Ts)] = hold * xi[k]
  Eigen::MatrixXd A, B;  ///< the continuous plant x' = A x + B u behind the hold
  double Ts = 0.0;       ///< s
  bool computation_delay = false;

  int plant_states() const { return static_cast<int>(A.rows()); }
  int loop_states() const { return static_cast<int>(Phi.rows()); }
};

/// Builds the sampled loop of plant (continuous, uses A, B2, C2) and a discrete controller.
/// Throws InputError when the plant is discrete, D22 != 0, the controller is continuous or
/// its dimensions do not match C2 / B2.
SampledLoop sample_loop(const GeneralizedPlant& plant, const StateSpace& controller, bool computation_delay = false);

/// The controller-independent parts of the loop algebra at one period Ts (s): the ZOH
/// plant and the Van Loan integrals over one period of [x; held u] for the cost weights and,
/// with the H2 terms, for z'z, with the sampled process noise and the intra-sample noise
/// power. Prepared once, they serve every controller evaluated on that plant (the methods
/// at one rate, the parameter draws of margins.h) without repeating the exponentials.
struct SampledPlant {
  GeneralizedPlant plant;           ///< the continuous plant
  double Ts = 0.0;                  ///< s
  Eigen::MatrixXd Ad, Bd;           ///< ZOH
  Eigen::MatrixXd cost_per_period;  ///< (n+m) square, empty when prepared without a cost
  Eigen::MatrixXd z_per_period;     ///< (n+m) square, of [C1 D12]'[C1 D12]; empty without the H2 terms
  Eigen::MatrixXd process_noise;    ///< n x n, Van Loan covariance of B1 w over a period
  double intersample_power = 0.0;   ///< intersample_noise_power(plant, Ts)
};

/// Prepares SampledPlant; `cost` may be null (no cost terms). Throws InputError as
/// sample_loop for the plant, for Ts <= 0 or not finite, for cost weights that do not fit,
/// and (with h2_terms) when B1 D21' != 0.
SampledPlant sample_plant(const GeneralizedPlant& plant, double Ts, const QuadraticCost* cost, bool h2_terms);

/// sample_loop on a prepared plant; the controller's Ts must be the plant's (InputError).
SampledLoop sample_loop(const SampledPlant& plant, const StateSpace& controller, bool computation_delay = false);

/// Eigenvalues of Phi (the closed-loop poles in the z-plane).
Eigen::VectorXcd loop_poles(const SampledLoop& loop);
/// max |eig(Phi)|; the loop is asymptotically stable iff it is < 1.
double spectral_radius(const SampledLoop& loop);

/// The exact continuous-time cost  int_0^inf x'Qx + 2x'Nu + u'Ru dt  of the hybrid loop
/// from x(0) = x0 with the controller state and u[-1] zero: the per-period cost matrix of
/// [x; held u] from one Van Loan exponential, summed over all periods by a discrete
/// Lyapunov equation. +infinity when the loop is not stable. Throws InputError on
/// dimension mismatch.
double sampled_data_cost(const SampledLoop& loop, const QuadraticCost& cost,
                         const Eigen::Ref<const Eigen::VectorXd>& x0);

/// sampled_data_cost with the prepared cost terms of `plant` (prepared with a cost; the loop
/// must be sample_loop(plant, ...)): InputError otherwise.
double sampled_data_cost(const SampledPlant& plant, const SampledLoop& loop,
                         const Eigen::Ref<const Eigen::VectorXd>& x0);

/// The same cost for a continuous plant x' = A x + B2 u, y = C2 x, and a continuous
/// controller (Ts = 0): x0' P x0 with P from the continuous Lyapunov equation of the closed
/// loop. +infinity when the closed loop is not stable.
double continuous_loop_cost(const GeneralizedPlant& plant, const StateSpace& controller, const QuadraticCost& cost,
                            const Eigen::Ref<const Eigen::VectorXd>& x0);

/// The H2 norm of a hybrid loop, defined as the root mean power of the continuous z(t),
///   sqrt( lim_{k->inf} E (1/Ts) int_{t_k}^{t_k+Ts} z(t)'z(t) dt ),
/// with w unit-intensity white noise; the controller samples y(t_k) after an averaging
/// anti-alias filter over the previous period, so the measurement noise it sees is
/// D21 wbar[k] with covariance D21 D21' / Ts. The plant's white noise between samples is
/// accounted for exactly (Van Loan), including its contribution within each period, so the
/// value tends to the continuous H2 norm of the loop as Ts -> 0.
/// +infinity when the loop is unstable or D11 != 0. Throws InputError when B1 D21' != 0
/// (process and measurement noise must be independent) or on dimension mismatch.
double sampled_data_h2_norm(const GeneralizedPlant& plant, const StateSpace& controller,
                            bool computation_delay = false);

/// sampled_data_h2_norm with the prepared H2 terms of `plant` (prepared with h2_terms) for
/// the loop sample_loop(plant, controller, delay); InputError otherwise.
double sampled_data_h2_norm(const SampledPlant& plant, const SampledLoop& loop, const StateSpace& controller);

/// The discrete generalized plant whose discrete H2 norm with a controller (no computation
/// delay) equals sampled_data_h2_norm for that controller up to the intra-sample noise
/// term (which no controller can change): Ad, B2d from the ZOH; B1d with
/// B1d B1d' = [Van Loan process-noise covariance, 0; 0, D21 D21'/Ts] factored; C1d, D12d with
/// [C1d D12d]'[C1d D12d] = (Van Loan cost of z over one period) / Ts; C2d = C2 and
/// D21d = [0, D21/sqrt(Ts)]. The discrete H2 design on it is the sampled-data H2 optimum.
GeneralizedPlant sampled_h2_plant(const GeneralizedPlant& plant, double Ts);

/// The part of sampled_data_h2_norm^2 that comes from the plant noise inside each period
/// (controller-independent): (1/Ts) int_0^Ts tr(C1 W(t) C1') dt, W(t) the covariance of the
/// plant state driven by B1 w alone from 0 at the period start.
double intersample_noise_power(const GeneralizedPlant& plant, double Ts);

/// Options of the search for the largest stable sample period.
struct StabilityLimitSearch {
  double Ts_min_s = 1e-4;            ///< first period of the scan, s
  double Ts_max_s = 10.0;            ///< scan end, s; no instability up to here means unbounded
  double scan_ratio = 1.01;          ///< geometric step of the bracketing scan
  double relative_tolerance = 1e-6;  ///< bisection stops at (b - a) / a below this
};

/// Largest stable period of a family of sampled loops, loop_at(Ts): a geometric scan from
/// Ts_min_s finds the first unstable period (spectral radius >= 1, or loop_at throwing
/// NumericalError because the discretization does not exist there), then bisection
/// narrows [last stable, first unstable]. Returns nullopt when no instability is found up
/// to Ts_max_s. Throws NumericalError when the loop is already unstable at Ts_min_s.
std::optional<double> largest_stable_period(const std::function<SampledLoop(double)>& loop_at,
                                            const StabilityLimitSearch& search = {});

}  // namespace sdtk
