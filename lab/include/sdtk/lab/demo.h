#pragma once
// The flight of section 5.6: the waypoint square with 0.3 m corners, back to the origin,
// flown by one block-diagonal discrete controller for the whole QBall-X4 (15 measured
// states in, 4 commands out): X and Y by the H2 design (5.81)-(5.83) or by LQR, altitude
// and yaw by their own LQR loops, all about the hover trim.
#include <string>
#include <utility>
#include <vector>

#include "sdtk/model/io.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/model/waypoints.h"
#include "sdtk/runtime/bench.h"

namespace sdtk::lab {

// waypoint_square() and waypoint_schedule() live in sdtk/model/waypoints.h (compare simulates
// the same task).

/// Parses "x,y;x,y;..." (m) or "square". Throws InputError naming the bad entry.
std::vector<std::pair<double, double>> parse_waypoints(const std::string& text);

enum class DemoDesign { kH2, kLqr };

/// The composed controller file for the QBall-X4 with period Ts (s): X and Y by
/// h2_synthesis(h2_position_plant(...)) discretized by Tustin (kH2) or by continuous LQR
/// with Q = I5, R = 1 (kLqr, a static gain); altitude and yaw by LQR with Q = I, R = 1.
/// Provenance names each block. Throws what the designs throw.
ControllerFile demo_controller(const qball::Parameters& p, DemoDesign design, double Ts_s);

/// The checks `sdtk run controller` makes before any DDS entity exists: discrete, and
/// reading the 15 QBall-X4 states and writing its 4 commands; `file` names it in messages.
/// Throws InputError saying which command to use instead.
void require_qball_controller(const StateSpace& controller, const std::string& file);

/// What `sdtk bench runtime` flies and times at rate_hz (> 0, finite): the H2 demo controller
/// (demo_controller(p, kH2, 1 / rate_hz)) with the hover command as its trim, and the 6-state
/// H2 X-position controller of the seed plant alone, discretized by Tustin. Throws InputError
/// for a bad rate, otherwise what the designs throw.
runtime::BenchControllers bench_controllers(const qball::Parameters& p, double rate_hz);

}  // namespace sdtk::lab
