#include "ypsrig/drivers/device.hpp"

namespace ypsrig::drivers {

const char* to_string(LifecycleState s) {
  switch (s) {
    case LifecycleState::kUnconfigured:
      return "unconfigured";
    case LifecycleState::kConfigured:
      return "configured";
    case LifecycleState::kActive:
      return "active";
  }
  return "?";
}

Error state_error(const std::string& device, const char* call, LifecycleState actual,
                  const char* required) {
  return Error{ErrorCode::kState,
               std::string(call) + " needs the device " + required + ", it is " + to_string(actual),
               false, device, call};
}

}  // namespace ypsrig::drivers
