#pragma once
// Hybrid simulation of the X-axis loop of the nonlinear QBall-X4 (model/qball_x4.h): the
// plant is integrated in continuous time (qball::advance: adaptive Dormand-Prince, exact
// stop at every sample instant, command held), the controller runs at its Ts on samples of
// [X, X', theta, theta', v_theta]. The other axes stay at hover (u_z = hover command). The
// commands go through the motor limits of the model (qball::saturate, inside nonlinear_rhs).
// The metrics are discretize's (HybridMetrics, HybridMetricsTracker in discretize/hybrid.h),
// with X the position and theta the tilt.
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
// qball_axis_vehicle wraps these runs as the vehicle `sdtk compare` flies the QBall-X4 designs
// on (CompareDesign::vehicle, lab/qball_designs.h).
#include <Eigen/Dense>
#include <cstdint>
#include <optional>

#include "sdtk/discretize/compare.h"
#include "sdtk/discretize/hybrid.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/model/state_space.h"
#include "sdtk/model/waypoints.h"

namespace sdtk::lab {

struct QballAxisSetup {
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

/// The loop with a discrete controller (Ts > 0, inputs = measurement rows, one output).
/// Throws InputError on dimension mismatch or a continuous controller.
HybridResult simulate_qball_axis(const StateSpace& controller, const QballAxisSetup& setup);

/// The loop with a continuous controller (Ts = 0), plant and controller integrated together
/// (Dormand-Prince, output every 1 ms); disturbances are not simulated here (the setup's
/// flag must be off, InputError otherwise). intersample_error_m is 0 by definition.
HybridResult simulate_qball_axis_continuous(const StateSpace& controller, const QballAxisSetup& setup);

/// The nonlinear QBall-X4 X axis of the parameters p as compare()'s vehicle (name "nonlinear
/// QBall-X4"), measured through `measurement` (ny x 5 of [X, X', theta, theta', v_theta]).
/// For a request it runs, with p, the request's options (simulation_s, computation_delay,
/// seed) and the design's X(0) = x0(0): the initial offset (recorded when asked), for a
/// discrete controller the same with disturbances (not recorded), and the waypoint task
/// options.task (recorded when asked); a continuous controller through
/// simulate_qball_axis_continuous, without the disturbed run. Its check refuses (InputError) a
/// design whose plant has fewer than 5 states (the first five must be [X, X', theta, theta',
/// v_theta]) or a measurement without 5 columns. Its command limit is the smaller side of the
/// motor range about hover, min(hover - pwm_min, pwm_max - hover) of p.
VehicleSimulation qball_axis_vehicle(const Eigen::MatrixXd& measurement, const qball::Parameters& p);

}  // namespace sdtk::lab
