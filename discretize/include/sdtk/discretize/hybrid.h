#pragma once
// Hybrid simulation of the X-axis loop of the nonlinear QBall-X4 (model/qball_x4.h): the
// plant is integrated in continuous time (qball::advance: adaptive Dormand-Prince, exact
// stop at every sample instant, command held), the controller runs at its Ts on samples of
// [X, X', theta, theta', v_theta]. The other axes stay at hover (u_z = hover command).
//
// With disturbances on, the seed's wind (5.80), x_w' = A_w1 x_w + B_w1 w1 with w1 unit
// white noise, is sampled exactly (Van Loan) and enters the X rows through W1 C_w1 x_w,
// held over each period; the measurement gets W2 times unit white noise averaged over the
// period (covariance W2^2 / Ts per sample), the noise model of sampled_data_h2_norm.
#include <Eigen/Dense>
#include <cstdint>
#include <optional>
#include <vector>

#include "sdtk/model/qball_x4.h"
#include "sdtk/model/state_space.h"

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
};

struct HybridMetrics {
  /// Last time |X| is outside 2 % of |X(0)|; nullopt when it has not settled at the end.
  std::optional<double> settling_time_s;
  double overshoot_percent = 0;  ///< largest excursion past 0, in % of |X(0)|
  double peak_u = 0;             ///< max |u_theta| over the run (PWM units)
  /// Largest |X(t) - chord through X(t_k), X(t_k+1)| inside a period, at the integrator's
  /// accepted steps: what the sampled model does not see, m.
  double intersample_error_m = 0;
  bool diverged = false;  ///< |X| > 100 |X(0)| or |theta| > 1.5 rad (flipped); run stopped there
};

struct TrajectoryPoint {
  double t_s, X_m, theta_rad, u;
};

struct HybridResult {
  HybridMetrics metrics;
  std::vector<TrajectoryPoint> trajectory;  ///< when setup.record
};

/// The loop with a discrete controller (Ts > 0, inputs = measurement rows, one output).
/// Throws InputError on dimension mismatch or a continuous controller.
HybridResult simulate_hybrid(const StateSpace& controller, const HybridSetup& setup);

/// The loop with a continuous controller (Ts = 0), plant and controller integrated together
/// (Dormand-Prince, output every 1 ms); disturbances are not simulated here (the setup's
/// flag must be off, InputError otherwise). intersample_error_m is 0 by definition.
HybridResult simulate_continuous(const StateSpace& controller, const HybridSetup& setup);

}  // namespace sdtk
