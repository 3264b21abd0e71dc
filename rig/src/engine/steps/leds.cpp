// leds: only `off` is a step of its own (measure and check light them).
#include "../executor_support.hpp"

namespace ypsrig::rig::engine {

Result<void> HardwareExecutor::leds(StepContext&, const procedure::LedsStep&) {
  return dev_.leds.all_off();
}

}  // namespace ypsrig::rig::engine
