#pragma once
// Hybrid simulation of the X-axis loop of the nonlinear QBall-X4 (model/qball_x4.h): the
// plant is integrated in continuous time (qball::advance: adaptive Dormand-Prince, exact
// stop at every sample instant, command held), the controller runs at its Ts on samples of
// [X, X', theta, theta', v_theta]. The other axes stay at hover (u_z = hover command). The
// commands go through the motor limits of the model (qball::saturate, inside nonlinear_rhs).
//
// Two scenarios: the thesis's initial offset (X(0) = initial_X_m, regulated to 0, 5.5.2) and,
// with `task` set, the lab's task of 5.6 on the X axis: from hover at the origin the X
// set-points of the waypoint square with its ramps (model/waypoints.h, the schedule the
// runtime flies), the controller fed e = y - measurement * r(t_k).
//
// With disturbances on, the seed's wind [Thesis, (5.80)], x_w' = A_w1 x_w + B_w1 w1 with w1 unit
// white noise, is sampled exactly (Van Loan) and enters the X rows through W1 C_w1 x_w,
// held over each period; the measurement gets W2 times unit white noise averaged over the
// period (covariance W2^2 / Ts per sample), the noise model of sampled_data_h2_norm.
//
// simulate_linear does the same for a linear continuous plant (any GeneralizedPlant, no
// disturbance), the simulation of `sdtk compare --plant`.
#include <Eigen/Dense>
#include <cstdint>
#include <optional>
#include <vector>

#include "sdtk/discretize/sampled_data.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/model/state_space.h"
#include "sdtk/model/waypoints.h"

namespace sdtk {

struct HybridSetup {
  qball::Parameters parameters;
  /// ny x 5: y = measurement [X, X', theta, theta', v_theta] (+ noise); I5 for state feedback.
  Eigen::MatrixXd measurement = Eigen::MatrixXd::Identity(5, 5);
  double initial_X_m = 0.5;  ///< thesis initial state [0.5 0 0 0 0], hover otherwise
  double duration_s = 15.0;
  bool computation_delay = false;  ///< u[k] applied at t_{k+1}
  bool disturbances = false;       ///< wind through W1 and measurement noise W2
  qball::H2Weights weights;        ///< W1, W2 and the wind filter
  std::uint64_t seed = 1;          ///< of the noise generator (std::mt19937_64)
  bool record = false;             ///< keep the trajectory (for figures)
  /// The waypoint task instead of the initial offset: X(0) = 0 and the run lasts
  /// task->duration_s() (initial_X_m and duration_s are not used).
  std::optional<WaypointTask> task;
};

/// Metrics of one run. Scale: |X(0)| for the initial offset, the largest X step between
/// waypoints for the task. Each segment (the offset, or one waypoint) has a target and a step.
struct HybridMetrics {
  /// Last time |X - r(t)| is outside 2 % of the scale; nullopt when not settled at the end.
  std::optional<double> settling_time_s;
  /// Largest excursion past a segment's target in the direction of its step, in % of the
  /// step (the offset: past 0 in % of |X(0)|).
  double overshoot_percent = 0;
  double peak_u = 0;  ///< max |u| the controller commanded (PWM units; before saturation)
  /// Largest |X(t) - chord through X(t_k), X(t_k+1)| inside a period, at the integrator's
  /// accepted steps: what the sampled model does not see, m.
  double intersample_error_m = 0;
  bool diverged = false;                ///< |X| > 100 x the scale or |theta| > 1.5 rad (flipped); run stopped there
  std::optional<double> diverged_at_s;  ///< when it diverged
  /// Time any motor command is at its limit (held commands: whole periods), s; nullopt for a
  /// linear plant (no limits).
  std::optional<double> saturated_s;
  std::optional<double> max_tilt_rad;  ///< max |theta|; nullopt for a linear plant
  double simulated_s = 0;              ///< the run's length (up to the divergence)
};

struct TrajectoryPoint {
  double t_s, X_m, theta_rad, u;
  double X_ref_m = 0;  ///< the set-point in force (0 for the initial offset)
};

struct HybridResult {
  HybridMetrics metrics;
  std::vector<TrajectoryPoint> trajectory;  ///< when setup.record
  /// int_0^t_end x'Qx + 2x'Nu + u'Ru dt along the run (simulate_linear with a cost only;
  /// t_end is the duration, or where the run stopped when it diverged).
  std::optional<double> cost;
};

/// The loop with a discrete controller (Ts > 0, inputs = measurement rows, one output).
/// Throws InputError on dimension mismatch or a continuous controller.
HybridResult simulate_hybrid(const StateSpace& controller, const HybridSetup& setup);

/// The loop with a continuous controller (Ts = 0), plant and controller integrated together
/// (Dormand-Prince, output every 1 ms); disturbances are not simulated here (the setup's
/// flag must be off, InputError otherwise). intersample_error_m is 0 by definition.
HybridResult simulate_continuous(const StateSpace& controller, const HybridSetup& setup);

/// Setup of simulate_linear: the linear continuous plant from x0, for duration_s.
struct LinearSimulationSetup {
  Eigen::VectorXd x0;  ///< initial plant state; x0(0) != 0 (the metrics' scale)
  double duration_s = 15.0;
  bool computation_delay = false;     ///< u[k] applied at t_{k+1} (discrete controllers)
  std::optional<QuadraticCost> cost;  ///< when set, its integral is returned in HybridResult::cost
  bool record = false;                ///< keep the trajectory (X_m = x_1, theta_rad = NaN)
};

/// Simulation of the *linear* continuous plant x' = A x + B2 u, y = C2 x of a generalized
/// plant (B1 w is not driven: no disturbance) in closed loop with a controller. A discrete
/// controller (Ts > 0) gives the hybrid loop: the plant is integrated with Boost.Odeint's
/// adaptive Dormand-Prince 5(4) (tolerances 1e-12 abs, 1e-10 rel) with an exact stop at
/// every sample instant and u held over each period. A continuous controller (Ts = 0) is
/// integrated together with the plant, output every 1 ms (intersample_error_m is then 0).
/// The metrics are those of HybridMetrics with X := x_1, the first plant state, and
/// u_theta := the largest |u_i|; the run counts as diverged (and stops) when
/// |x_1| > 100 |x_1(0)|, ||x||_inf > 1e6 ||x0||_inf or anything is not finite.
/// Throws InputError when the plant is discrete, D22 != 0, x0 has the wrong size or
/// x0(0) == 0, the duration is not positive, or the controller does not fit C2 / B2.
HybridResult simulate_linear(const GeneralizedPlant& plant, const StateSpace& controller,
                             const LinearSimulationSetup& setup);

}  // namespace sdtk
