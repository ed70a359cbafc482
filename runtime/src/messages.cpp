#include "sdtk/runtime/messages.h"

namespace sdtk::runtime {

const char* to_string(CommandStatus s) {
  switch (s) {
    case CommandStatus::kOk: return "ok";
    case CommandStatus::kHold: return "hold";
    case CommandStatus::kSafe: return "safe";
    case CommandStatus::kCompensated: return "compensated";
    case CommandStatus::kHoldSetpoint: return "hold-setpoint";
    case CommandStatus::kLevel: return "level";
    case CommandStatus::kDescend: return "descend";
    case CommandStatus::kNoSetpoint: return "no-setpoint";
    case CommandStatus::kImuLost: return "imu-lost";
    case CommandStatus::kVehicleLevel: return "vehicle-level";
  }
  return "unknown";
}

}  // namespace sdtk::runtime
