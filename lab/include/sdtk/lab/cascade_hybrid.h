#pragma once
// Hybrid simulation of the nonlinear QBall-X4 (model/qball_x4.h) flown by a cascade at two
// rates ([Thesis, section 5.6, Fig. 5.6]): inner loops at Ti on on-board states, outer loops
// at To = N Ti on positions, outer outputs feeding inner set-points (or a plant input
// directly, as the altitude loop's u_z). The 15-state model is integrated by qball::advance
// (adaptive Dormand-Prince, exact stop at every inner instant, commands held); at an outer
// instant the outer loops step first, so the inner loops use the fresh set-points.
#include <Eigen/Dense>
#include <limits>
#include <optional>
#include <vector>

#include "sdtk/model/qball_x4.h"
#include "sdtk/model/state_space.h"

namespace sdtk::lab {

/// One discrete loop: e = x(measured) - set-point(measured), output = controller(e).
struct QballCascadeLoop {
  StateSpace controller;      ///< discrete (Ts = Ti for inner loops, To for outer ones), one output
  std::vector<int> measured;  ///< QBall-X4 state indices it reads (qball_x4.h order)
  bool inner = true;          ///< at Ti (on board) or To (motion capture)
  /// The output is added to QBall-X4 input `input` (0..3, about hover: u_z adds to the hover
  /// command) when >= 0; otherwise it is the set-point of state `set_point_of` (an angle an
  /// inner loop measures).
  int input = -1;
  int set_point_of = -1;
  /// The output is clamped to [-output_limit, output_limit] before use (the flight file's
  /// set-point limits: tilt set-points, the thrust offset); the controller state is not.
  double output_limit = std::numeric_limits<double>::infinity();
};

/// A position set-point from t_s on (the first applies from t = 0).
struct CascadeWaypoint {
  double t_s = 0.0;
  double X_m = 0.0, Y_m = 0.0, Z_m = 0.0;
};

struct QballCascadeSetup {
  qball::Parameters parameters;
  std::vector<QballCascadeLoop> loops;
  double Ti_s = 0.002;
  int ratio = 5;  ///< To = ratio * Ti
  /// Added to the hover state at the origin at t = 0 (e.g. X = 0.5 m: the compare offset).
  qball::State initial_offset = qball::State::Zero();
  std::vector<CascadeWaypoint> waypoints;  ///< empty: hold the origin
  double duration_s = 15.0;
  bool record = false;  ///< keep the trajectory at the inner instants
};

struct CascadePoint {
  double t_s;
  double X_m, Y_m, Z_m, theta_rad, phi_rad;
  double u_theta, u_phi;
};

struct QballCascadeResult {
  /// Time from the last set-point change (t = 0 without waypoints) to the last inner instant
  /// the distance to the position set-point exceeded 1 cm; nullopt when not settled at the end.
  std::optional<double> settling_time_s;
  double peak_u = 0;        ///< max |u_theta|, |u_phi| over the run, PWM
  double max_tilt_rad = 0;  ///< max |theta|, |phi|
  /// Distance to each waypoint at the end of its hold (the next waypoint's t_s or the end), m.
  std::vector<double> waypoint_error_m;
  bool diverged = false;  ///< a tilt beyond 1.5 rad, a position beyond 50 m or a non-finite state
  std::vector<CascadePoint> trajectory;
};

/// Runs the cascade. Throws InputError when a loop does not fit (inputs != measured states,
/// not one output, wrong period, index out of range, a set-point target another loop does
/// not measure), Ti or the ratio are not positive, or the duration is not positive.
QballCascadeResult simulate_qball_cascade(const QballCascadeSetup& setup);

/// The waypoint task [Thesis, section 5.6]: [0.3, 0.3], [-0.3, 0.3], [-0.3, -0.3], [0.3, -0.3],
/// back to the origin, each held hold_s seconds from t = 0.
std::vector<CascadeWaypoint> thesis_waypoints(double hold_s = 5.0);

}  // namespace sdtk::lab
