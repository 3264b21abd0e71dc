#include "ypsrig/rig/rig_factory.hpp"

#include "ypsrig/drivers/sim/sim_devices.hpp"

namespace ypsrig::rig {

namespace {

[[noreturn]] void unsupported(const std::optional<YamlNode>& device, const std::string& driver,
                              const char* section) {
  const std::string expected = std::string("a driver this build supports for '") + section +
                               "' ('sim'; '" + driver + "' is not built in yet)";
  if (device) device->at("driver").fail(expected);
  throw ConfigError({}, std::string(section) + ".driver", driver, expected);
}

}  // namespace

RigDevices build_rig(const RigDescription& rig, const RigFactoryOptions& options) {
  RigDevices d;
  if (rig.any_sim()) {
    d.clock = std::make_unique<drivers::SimClock>(options.sim_clock_scale);
    d.world = std::make_unique<drivers::sim::SimWorld>(sim_world_config(rig), *d.clock);
  } else {
    d.clock = std::make_unique<drivers::SteadyClock>();
  }
  if (rig.stage.driver == "sim")
    d.stage = std::make_unique<drivers::sim::SimStage>(*d.world);
  else
    unsupported(rig.stage.node, rig.stage.driver, "stage");
  if (rig.leds.driver == "sim")
    d.leds = std::make_unique<drivers::sim::SimLedBank>(*d.world);
  else
    unsupported(rig.leds.node, rig.leds.driver, "leds");
  if (rig.ccd.driver == "sim")
    d.ccd = std::make_unique<drivers::sim::SimCcdArray>(*d.world);
  else
    unsupported(rig.ccd.node, rig.ccd.driver, "ccd");
  return d;
}

}  // namespace ypsrig::rig
