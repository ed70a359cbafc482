#pragma once
// The flight file (YAML): how the cascade of section 5.6 [Thesis] is composed from the user's own
// per-loop designs, with its rates, set-point limits and fallback settings.
//
//   inner_rate_hz: 500            # attitude node (on board)
//   outer_rate_hz: 100            # position node (motion capture)
//   loops:                        # discrete controller files, relative to the flight file
//     pitch: pitch.yaml           # reads [theta, theta', v_theta] - [theta_ref, 0, 0], writes u_theta
//     roll: roll.yaml             # reads [phi, phi', v_phi] - [phi_ref, 0, 0], writes u_phi
//     yaw: yaw.yaml               # reads [psi, psi'], writes u_psi
//     x: x.yaml                   # reads X - X_ref, writes theta_ref (rad)
//     y: y.yaml                   # reads Y - Y_ref, writes phi_ref (rad)
//     altitude: altitude.yaml     # reads Z - Z_ref, writes u_z - hover (PWM)
//   compensation:                 # optional: delay-compensation models (degradation.h)
//     attitude: {A: .., B: .., C: .., L: ..}   # discrete at the inner rate; L optional (C = I)
//     position: {A: .., B: .., C: .., L: ..}   # discrete at the outer rate
//   limits: {tilt_rad: 0.35}      # |theta_ref|, |phi_ref| at most this
//   fallback: {hold_s: 0.1, level_s: 2, descent_rate_m_s: 0.2, max_age_s: 0.15, watchdog_s: 0.3,
//              leveller_s: 0.02,   # watchdog_s, leveller_s: the plant's (run plant --flight)
//              brake_gain_1_s: 1.5, # attitude node without set-points (degradation.h)
//              rejoin_s: 1}         # a (re)started position node's reference ramp
//
// Every controller must be discrete with Ts = 1 / its node's rate and have the sizes above.
// Unknown and duplicate keys are refused (InputError naming the file, the key and the line).
#include <Eigen/Dense>
#include <array>
#include <optional>
#include <string>

#include "sdtk/model/io.h"
#include "sdtk/model/qball_x4.h"
#include "sdtk/runtime/degradation.h"

namespace sdtk::runtime {

/// The loops in flight-file order; inner ones first.
inline constexpr std::array<const char*, 6> kFlightLoops{"pitch", "roll", "yaw", "x", "y", "altitude"};
/// Inputs and outputs each loop's controller must have, in kFlightLoops order.
inline constexpr std::array<int, 6> kFlightLoopInputs{3, 3, 2, 1, 1, 1};

/// A compensation model with its observer gain (L empty: identity).
struct CompensationSpec {
  StateSpace model;
  Eigen::MatrixXd L;
};

struct FlightFile {
  double inner_rate_hz = 500;
  double outer_rate_hz = 100;
  std::array<std::string, 6> loop_files;  ///< as written in the file (relative paths kept)
  std::array<ControllerFile, 6> loops;    ///< loaded, in kFlightLoops order
  std::optional<CompensationSpec> attitude_compensation, position_compensation;
  double tilt_limit_rad = qball::kTiltSetpointLimitRad;
  FallbackSettings fallback;

  /// Block diagonal of pitch, roll, yaw: 8 inputs, 3 outputs [u_theta, u_phi, u_psi].
  StateSpace attitude_controller() const;
  /// Block diagonal of x, y, altitude: 3 inputs [X, Y, Z], 3 outputs [theta_ref, phi_ref, u_z - hover].
  StateSpace position_controller() const;
  /// Throws InputError (prefixed with `what`) when rates, sizes, periods, limits or
  /// fallback settings do not fit (the checks load_flight makes).
  void validate(const std::string& what) const;
};

/// Reads and validates a flight file; controller paths are relative to its folder.
FlightFile load_flight(const std::string& path);
/// Writes the flight file and, beside it, each loop's controller file under its loop_files
/// name. Nothing is written when validate() fails.
void save_flight(const std::string& path, const FlightFile& flight);

}  // namespace sdtk::runtime
