#pragma once
// Hybrid simulation of a linear continuous plant with a discrete controller (the plant
// integrated in continuous time, exact stop at every sample instant, command held) and the
// metrics every hybrid run reports, also the vehicle simulations above this part (the
// QBall-X4 X axis in lab/axis_hybrid.h, flown by `sdtk compare` through
// CompareDesign::vehicle): settling, overshoot, peak command, inter-sample error,
// divergence, saturation and tilt, accumulated point by point by HybridMetricsTracker.
//
// simulate_linear runs any GeneralizedPlant (no disturbance): the simulation of
// `sdtk compare --plant`.
#include <Eigen/Dense>
#include <cstddef>
#include <optional>
#include <vector>

#include "sdtk/discretize/sampled_data.h"
#include "sdtk/model/state_space.h"

namespace sdtk {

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

/// A part of a run with one target: the initial offset's 0, or one waypoint's value.
struct MetricsSegment {
  double from_s = 0;  ///< start time, s (the first segment starts at 0)
  double target = 0;  ///< the value the tracked output should reach
  double step = 0;    ///< target minus the previous segment's target (the offset: -X(0))
};

/// Accumulates HybridMetrics over a run of one tracked output X (the first plant state, or
/// the vehicle's X position) and a tilt angle, point by point in time order. `scale` (> 0)
/// is the metrics' scale (|X(0)|, or the largest step between segments); `segments` are in
/// time order, the first from 0. Divergence (the run stops there): X not finite,
/// |X| > 100 scale, or |tilt| >= 1.5 rad (flipped; pass 0 without a tilt). Throws InputError
/// when segments is empty or the scale is not positive.
class HybridMetricsTracker {
 public:
  HybridMetricsTracker(std::vector<MetricsSegment> segments, double scale);
  /// The output X and tilt at t, the set-point X_ref in force there (the 2 % settling band is
  /// around it). Returns false once the response has diverged.
  bool add(double t, double X, double X_ref, double tilt_rad);
  void add_command(double u);     ///< a commanded |u| (peak_u)
  void add_saturated(double dt);  ///< dt more seconds with a command at its limit
  void set_diverged(double t);    ///< the caller's own divergence test failed at t
  /// |X - chord| inside a period (intersample_error_m is the largest).
  void add_chord_error(double e);
  /// The metrics of a run that ended at end_t. `vehicle`: saturated_s and max_tilt_rad are
  /// set (a plant with motor limits and a tilt), nullopt otherwise (a linear plant).
  HybridMetrics finish(double end_t, bool vehicle);

 private:
  std::vector<MetricsSegment> segments_;
  double scale_;
  double last_outside_ = 0.0, max_tilt_ = 0.0, saturated_ = 0.0;
  std::size_t segment_ = 0;
  HybridMetrics m_;
};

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
