#pragma once
// Exact analysis of a two-rate cascade around a continuous LTI plant ([Thesis, section 5.6,
// Fig. 5.6]: an inner loop at the lab rate, an outer loop at the motion-capture rate):
//
//   plant        x' = A x + B u                       (continuous, ZOH on u)
//   inner, Ti    xi[k+1] = Ai xi[k] + Bi [y_i[k]; r[k]],  u[k] = Ci xi[k] + Di [y_i[k]; r[k]],
//                y_i[k] = C_inner x(k Ti),  r[k] = M v(k Ti)
//   outer, To    xo[j+1] = Ao xo[j] + Bo y_o[j],  v[j] = Co xo[j] + Do y_o[j],
//                y_o[j] = C_outer x(j To - outer delay),  v held over [j To, (j+1) To)
//
// with To = N Ti, N a positive integer (the sampling instants line up; a non-integer ratio is
// refused with RateRatioError). The loop is periodic with period To; it is lifted over that
// period (works cited: T. Chen and B. Francis, "Optimal Sampled-Data Control Systems",
// Springer 1995, ch. 8 and 10): the state at the outer instants,
//   s = [x; xi; xo; v; u held at the plant; inputs in flight; outer samples in flight],
// obeys s[j+1] = Phi s[j] exactly, so the cascade is asymptotically stable iff the spectral
// radius of Phi is < 1. The continuous-time cost int_0^inf x'Qx + 2x'Nu + u'Ru dt is the sum
// over periods of s[j]' W s[j], W summed from one Van Loan exponential per sub-interval of
// constant input (van_loan.h), and the sum over periods is one discrete Lyapunov equation.
//
// Delays (LoopDelays): the inner one sits between the inner hold and the plant input
// (u(t) = u[k] on [k Ti + d, (k+1) Ti + d), fractional parts exact by splitting the
// sub-interval at the switch, as zoh_with_input_delay does); the outer one is the age of the
// outer measurement (the motion-capture latency: the sample the outer loop uses at j To was
// taken at j To - d). A delay d of the set-point between the outer hold and the inner
// controller is the same loop as an outer measurement age of d rounded up to the next inner
// sample (the inner controller reads the set-point only at its own instants).
//
// simulate_multirate_linear integrates the same loop in continuous time (Boost.Odeint,
// exact stops at every event), a second, independent computation that the tests check the
// lifting against.
#include <Eigen/Dense>
#include <optional>
#include <vector>

#include "sdtk/discretize/sampled_data.h"
#include "sdtk/model/error.h"
#include "sdtk/model/state_space.h"

namespace sdtk {

/// The outer period is not an integer multiple of the inner one (or a period is not positive).
class RateRatioError : public InputError {
 public:
  using InputError::InputError;
};

/// The cascade of the header comment. Both controllers discrete (Ts > 0) for the lifting and
/// the simulation; both continuous (Ts = 0) for continuous_cascade_cost.
struct MultirateLoop {
  Eigen::MatrixXd A, B;       ///< plant, n x n and n x m
  Eigen::MatrixXd C_inner;    ///< ny_i x n: what the inner controller samples
  Eigen::MatrixXd C_outer;    ///< ny_o x n: what the outer controller samples
  StateSpace inner;           ///< inputs [y_i; r] (ny_i + nr), outputs u (m), Ts = Ti
  StateSpace outer;           ///< inputs y_o (ny_o), outputs v (nv), Ts = To
  Eigen::MatrixXd reference;  ///< M, nr x nv: r = M v

  int states() const { return static_cast<int>(A.rows()); }
  int inputs() const { return static_cast<int>(B.cols()); }
  /// Throws InputError naming the block whose size does not fit, or a non-finite entry.
  /// Periods are checked by ratio().
  void validate(const char* what = "multirate loop") const;
  /// N = To / Ti for discrete controllers. Throws RateRatioError unless both periods are
  /// positive and To / Ti is within 1e-9 of a positive integer.
  int ratio() const;
};

/// Extra delays in the cascade, s (finite, >= 0).
struct LoopDelays {
  double inner_s = 0.0;  ///< between the inner hold and the plant input
  double outer_s = 0.0;  ///< age of the outer measurement when the outer controller uses it
};

/// The loop lifted over one outer period.
struct MultirateLifting {
  Eigen::MatrixXd Phi;   ///< s[j+1] = Phi s[j]
  Eigen::MatrixXd cost;  ///< int over [j To, (j+1) To) of the running cost = s[j]' cost s[j]
  double Ti_s = 0.0, To_s = 0.0;
  int ratio = 0;
  int plant_states = 0;  ///< x is the first block of s; the rest of s is 0 at t = 0

  int lifted_states() const { return static_cast<int>(Phi.rows()); }
};

/// Lifts the loop (discrete controllers, To = N Ti) with the given delays; the running cost
/// of `cost` (zero weights when absent). Throws RateRatioError for a non-integer ratio,
/// InputError for sizes, continuous controllers, negative or non-finite delays.
MultirateLifting lift_multirate(const MultirateLoop& loop, const LoopDelays& delays = {},
                                const std::optional<QuadraticCost>& cost = std::nullopt);

/// Eigenvalues of Phi: the poles of the cascade over one outer period (z = e^{s To}).
Eigen::VectorXcd multirate_poles(const MultirateLifting& lifting);
/// max |eig(Phi)|; the cascade is asymptotically stable iff it is < 1.
double spectral_radius(const MultirateLifting& lifting);

/// The exact cost int_0^inf of the lifting's running cost from x(0) = x0 (controller states,
/// held values and pipelines 0): x0' P x0 with Phi' P Phi - P + cost = 0. +infinity when the
/// lifting is not stable. Throws InputError when x0 does not have plant_states entries.
double multirate_cost(const MultirateLifting& lifting, const Eigen::Ref<const Eigen::VectorXd>& x0);
/// The same over the first `periods` outer periods only (a finite sum, for any lifting).
double multirate_cost(const MultirateLifting& lifting, const Eigen::Ref<const Eigen::VectorXd>& x0, long periods);

/// The cost of the continuous cascade (both controllers continuous, Ts = 0, no delays) from
/// x0 by one continuous Lyapunov equation; +infinity when it is not stable.
double continuous_cascade_cost(const MultirateLoop& loop, const QuadraticCost& cost,
                               const Eigen::Ref<const Eigen::VectorXd>& x0);

/// The delay margin search: a scan for the first unstable delay, then bisection.
struct DelayMarginSearch {
  /// Scan: linear in steps of the loop's own period / steps_per_period over the first
  /// linear_periods periods, then geometric by geometric_ratio, up to max_delay_s.
  int steps_per_period = 4;
  int linear_periods = 8;
  double geometric_ratio = 1.05;
  double max_delay_s = 0.5;
  double absolute_tolerance_s = 1e-6;  ///< bisection stops below this bracket width
  void validate() const;               ///< throws InputError naming the field
};

/// The delay at which one loop's extra delay first makes the cascade unstable (the other
/// delay held at 0): stable for every delay below delay_s. nullopt with unbounded = true when
/// the scan reaches max_delay_s without an instability; nullopt and unbounded false when the
/// cascade is unstable without delay.
struct LoopDelayMargin {
  std::optional<double> delay_s;
  bool unbounded = false;
};
struct MultirateDelayMargins {
  LoopDelayMargin inner, outer;
};
MultirateDelayMargins multirate_delay_margins(const MultirateLoop& loop, const DelayMarginSearch& search = {});

/// What simulate_multirate_linear integrates and returns.
struct MultirateSimulationSetup {
  Eigen::VectorXd x0;
  double duration_s = 10.0;
  LoopDelays delays;
  std::optional<QuadraticCost> cost;
  double absolute_tolerance = 1e-12, relative_tolerance = 1e-10;
};
struct MultirateSimulation {
  double cost = 0.0;        ///< int_0^duration of the running cost (0 without weights)
  Eigen::VectorXd x_end;    ///< plant state at the end
  double peak_state = 0.0;  ///< max ||x(t)||_inf at the events
  bool diverged = false;    ///< ||x||_inf beyond 1e6 ||x0||_inf (run stopped there) or not finite
};

/// The cascade integrated in continuous time: the linear plant by Boost.Odeint's adaptive
/// Dormand-Prince 5(4) with an exact stop at every inner sample, input switch and outer
/// measurement instant, the two controllers stepped at their own instants on the values
/// sampled there, delayed commands and measurements kept in time-stamped queues. An
/// independent path to the numbers of lift_multirate (no lifted matrices). Throws like
/// lift_multirate, and InputError for x0 of the wrong size, a zero x0 or duration <= 0.
MultirateSimulation simulate_multirate_linear(const MultirateLoop& loop, const MultirateSimulationSetup& setup);

}  // namespace sdtk
