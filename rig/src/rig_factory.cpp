#include "ypsrig/rig/rig_factory.hpp"

#include <algorithm>

#include "ypsrig/drivers/sim/sim_devices.hpp"
#include "ypsrig/drivers/usb/usb_ccd_array.hpp"
#include "ypsrig/rig/config/usb_ccd_config.hpp"
#include "ypsrig/rig/modbus_devices.hpp"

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
    // A real driver (e.g. a Modbus stage in front of `ypsrig sim serve`) waits
    // and times out in real time: never let a shared simulated clock run faster.
    const bool real_driver =
        rig.stage.driver != "sim" || rig.leds.driver != "sim" || rig.ccd.driver != "sim";
    const double scale =
        real_driver ? std::max(options.sim_clock_scale, 1.0) : options.sim_clock_scale;
    d.clock = std::make_unique<drivers::SimClock>(scale);
    d.world = std::make_unique<drivers::sim::SimWorld>(sim_world_config(rig), *d.clock);
  } else {
    d.clock = std::make_unique<drivers::SteadyClock>();
  }
  if (rig.stage.driver == "sim")
    d.stage = std::make_unique<drivers::sim::SimStage>(*d.world);
  else if (rig.stage.driver == "modbus")
    d.stage = build_modbus_stage(rig.stage, *d.clock);
  else
    unsupported(rig.stage.node, rig.stage.driver, "stage");
  if (rig.leds.driver == "sim")
    d.leds = std::make_unique<drivers::sim::SimLedBank>(*d.world);
  else if (rig.leds.driver == "modbus")
    d.leds = build_modbus_leds(rig.leds);
  else
    unsupported(rig.leds.node, rig.leds.driver, "leds");
  if (rig.ccd.driver == "sim")
    d.ccd = std::make_unique<drivers::sim::SimCcdArray>(*d.world);
  else if (rig.ccd.driver == "usb" && rig.ccd.node)
    d.ccd =
        std::make_unique<drivers::UsbCcdArray>(parse_usb_ccd(*rig.ccd.node, rig.sensor), *d.clock);
  else
    unsupported(rig.ccd.node, rig.ccd.driver, "ccd");
  return d;
}

}  // namespace ypsrig::rig
