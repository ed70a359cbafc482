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

/// Command::status: what the controller did in that period.
enum class CommandStatus : unsigned {
  kOk = 0,    ///< computed from a fresh, finite measurement
  kHold = 1,  ///< no usable measurement: the last command held
  kSafe = 2,  ///< no usable measurement for more than the hold periods: the safe output
};

/// "ok", "hold", "safe" (logs, JSON).
const char* to_string(CommandStatus s);

}  // namespace sdtk::runtime
