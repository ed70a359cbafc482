#pragma once
// The lab's task of section 5.6 [Thesis]: the waypoint square with 0.3 m corners, back to the
// origin, each waypoint the hover equilibrium there, reached through set-point ramps. The
// runtime flies it (`sdtk run demo`, `sdtk run controller --waypoints`) and `sdtk compare`
// simulates it (the `simulation_task` scenario), both from this one schedule.
#include <Eigen/Dense>
#include <utility>
#include <vector>

#include "sdtk/model/qball_x4.h"

namespace sdtk {

/// r = `setpoint` from time `from_s` (plant sample time, s) until the next entry.
struct Setpoint {
  double from_s = 0;
  Eigen::VectorXd setpoint;
};

/// (X, Y) in m: (0.3, 0.3), (-0.3, 0.3), (-0.3, -0.3), (0.3, -0.3), (0, 0).
std::vector<std::pair<double, double>> waypoint_square();

/// Set-points of the 15 measured states: waypoint i from i * hold_s on, each the hover
/// equilibrium there (qball::hover), so that v_z's set-point is the hover command. With
/// ramp_s > 0 the set-point moves from the previous waypoint (the origin before the first)
/// in kRampSteps equal steps over ramp_s: a 0.6 m step at once tips the H2 loop over.
/// Throws InputError unless 0 < hold_s and 0 <= ramp_s < hold_s.
inline constexpr int kRampSteps = 20;
std::vector<Setpoint> waypoint_schedule(const qball::Parameters& p, const std::vector<std::pair<double, double>>& xy,
                                        double hold_s, double ramp_s = 0);

/// The task as `sdtk run demo` flies it by default: the square, 5 s per waypoint (25 s), 2 s
/// ramps.
struct WaypointTask {
  std::vector<std::pair<double, double>> xy = waypoint_square();
  double hold_s = 5.0;
  double ramp_s = 2.0;
  double duration_s() const { return hold_s * static_cast<double>(xy.size()); }
};

/// The entry of a schedule (from_s increasing) in force at t_s; nullptr before the first.
const Setpoint* setpoint_at(const std::vector<Setpoint>& schedule, double t_s);

}  // namespace sdtk
