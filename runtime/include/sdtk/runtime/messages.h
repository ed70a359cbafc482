#pragma once
// The idlc-generated message types (runtime/idl/sdtk_messages.idl) and what their fields mean.
#include "sdtk_messages.h"

namespace sdtk::runtime {

using Measurement = sdtk_msgs_Measurement;
using Command = sdtk_msgs_Command;

inline constexpr int kMaxOutputs = sdtk_msgs_kMaxOutputs;
inline constexpr int kMaxInputs = sdtk_msgs_kMaxInputs;

inline constexpr const char* kMeasurementTopic = "sdtk_measurement";
inline constexpr const char* kCommandTopic = "sdtk_command";
/// The cascade: on-board measurements (attitude, rates, rotor states) at the lab rate, the
/// motion-capture positions [X, Y, Z] at the outer rate (both Measurement), and the attitude
/// set-points [theta_ref, phi_ref, u_z] from the position node to the attitude node (Command).
inline constexpr const char* kImuTopic = "sdtk_imu";
inline constexpr const char* kMocapTopic = "sdtk_mocap";
inline constexpr const char* kSetpointTopic = "sdtk_setpoint";

/// Command::status: what the controller (or, in the cascade, the node that degraded) did in
/// that period. The attitude node passes the position node's status on unless its own is worse.
enum class CommandStatus : unsigned {
  kOk = 0,           ///< computed from a fresh, finite measurement
  kHold = 1,         ///< single: no usable measurement, the controller on its model's prediction
  kSafe = 2,         ///< single: longer, the same with the set-point at the predicted position (level hover)
  kCompensated = 3,  ///< a late measurement, propagated through the loop model by its age
  kHoldSetpoint = 4, ///< position data lost: the last attitude set-point held
  kLevel = 5,        ///< position data lost longer: level, hover on the altitude estimate
  kDescend = 6,      ///< position data lost longer still: level, descending at the set rate
  kNoSetpoint = 7,   ///< attitude node: no set-point (position node silent): level hover
  kImuLost = 8,      ///< attitude node: no on-board measurement, the attitude model's prediction
  kVehicleLevel = 9, ///< plant (cascade): no command for fallback.leveller_s, the vehicle's own leveller flies
};
inline constexpr int kCommandStatuses = 10;

/// "ok", "hold", "safe", "compensated", "hold-setpoint", "level", "descend", "no-setpoint",
/// "imu-lost", "vehicle-level" (logs, JSON).
const char* to_string(CommandStatus s);

}  // namespace sdtk::runtime
