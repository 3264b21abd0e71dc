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

Result<void> Device::configure() {
  if (state_ != LifecycleState::kUnconfigured)
    return fail(state_error(name(), "configure", state_, "unconfigured"));
  if (auto r = on_configure(); !r) return r;
  state_ = LifecycleState::kConfigured;
  return {};
}

Result<void> Device::activate() {
  if (state_ != LifecycleState::kConfigured)
    return fail(state_error(name(), "activate", state_, "configured"));
  if (auto r = on_activate(); !r) return r;
  state_ = LifecycleState::kActive;
  return {};
}

Result<void> Device::deactivate() {
  if (state_ != LifecycleState::kActive)
    return fail(state_error(name(), "deactivate", state_, "active"));
  auto r = on_deactivate();
  state_ = LifecycleState::kConfigured;  // no command after this, even if the safe state failed
  return r;
}

Result<void> Device::cleanup() {
  if (state_ != LifecycleState::kConfigured)
    return fail(state_error(name(), "cleanup", state_, "configured"));
  if (auto r = on_cleanup(); !r) return r;
  state_ = LifecycleState::kUnconfigured;
  return {};
}

}  // namespace ypsrig::drivers
