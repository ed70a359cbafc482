#include "sdtk/runtime/messages.h"

namespace sdtk::runtime {

const char* to_string(CommandStatus s) {
  switch (s) {
    case CommandStatus::kOk: return "ok";
    case CommandStatus::kHold: return "hold";
    case CommandStatus::kSafe: return "safe";
  }
  return "unknown";
}

}  // namespace sdtk::runtime
