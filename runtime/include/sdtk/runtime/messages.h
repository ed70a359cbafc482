#pragma once
// The idlc-generated message types (runtime/idl/sdtk_messages.idl) and what their fields mean.
#include "sdtk/model/enum_names.h"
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
  kOk = 0,            ///< computed from a fresh, finite measurement
  kHold = 1,          ///< single: no usable measurement, the controller on its model's prediction
  kSafe = 2,          ///< single: longer, the same with the set-point at the predicted position (level hover)
  kCompensated = 3,   ///< a late measurement, propagated through the loop model by its age
  kHoldSetpoint = 4,  ///< position data lost: the last attitude set-point held
  kLevel = 5,         ///< position data lost longer: level, hover on the altitude estimate
  kDescend = 6,       ///< position data lost longer still: level, descending at the set rate
  kNoSetpoint = 7,    ///< attitude node: no set-point (position node silent): level hover
  kImuLost = 8,       ///< attitude node: no on-board measurement, the attitude model's prediction
  kVehicleLevel = 9,  ///< plant (cascade): no command for fallback.leveller_s, the vehicle's own leveller flies
};
inline constexpr int kCommandStatuses = 10;

/// The names of the logs' status column and of the JSON.
inline constexpr EnumNames<CommandStatus, kCommandStatuses> kCommandStatusNames{
    {{CommandStatus::kOk, "ok"},
     {CommandStatus::kHold, "hold"},
     {CommandStatus::kSafe, "safe"},
     {CommandStatus::kCompensated, "compensated"},
     {CommandStatus::kHoldSetpoint, "hold-setpoint"},
     {CommandStatus::kLevel, "level"},
     {CommandStatus::kDescend, "descend"},
     {CommandStatus::kNoSetpoint, "no-setpoint"},
     {CommandStatus::kImuLost, "imu-lost"},
     {CommandStatus::kVehicleLevel, "vehicle-level"}}};
inline const char* to_string(CommandStatus s) { return enum_name(kCommandStatusNames, s); }

/// Whether a command with this status was computed on the measurement it echoes: fresh or
/// compensated, in any stage of the position data (a set-point held, level, descending, none:
/// the inner loop still answered its on-board sample). Not hold, safe, imu-lost (the model's
/// prediction) or vehicle-level. The plant's sensor-to-command latency and the demo's start of
/// the flight count these: with a constant motion-capture latency every inner command is
/// `compensated` (its set-point was), and counting kOk alone left the summary with no latency
/// and no degraded time at all.
constexpr bool computed_on_sample(CommandStatus s) {
  return s != CommandStatus::kHold && s != CommandStatus::kSafe && s != CommandStatus::kImuLost &&
         s != CommandStatus::kVehicleLevel;
}

}  // namespace sdtk::runtime
