#include "ypsrig/rig/config/usb_ccd_config.hpp"

#include <string>

namespace ypsrig::rig {
namespace {

long long int_in(const YamlNode& map, const char* key, long long fallback, long long lo,
                 long long hi) {
  auto n = map.find(key);
  if (!n) return fallback;
  const std::string expected = "an integer in " + std::to_string(lo) + ".." + std::to_string(hi);
  const long long v = n->as_int(expected);
  if (v < lo || v > hi) n->fail(expected);
  return v;
}

}  // namespace

drivers::UsbCcdArrayOptions parse_usb_ccd(const YamlNode& n, const solver::Sensor& sensor) {
  n.expect_keys({"driver", "vid", "pid", "serial", "master_clock_hz", "integration_us", "transfers",
                 "control_timeout_ms"});
  drivers::UsbCcdArrayOptions o;
  o.link.vid = static_cast<std::uint16_t>(int_in(n, "vid", o.link.vid, 0, 0xFFFF));
  o.link.pid = static_cast<std::uint16_t>(int_in(n, "pid", o.link.pid, 0, 0xFFFF));
  if (auto s = n.find("serial")) {
    o.link.serial = s->as_string("a serial number of at most 16 characters");
    if (o.link.serial.empty() || o.link.serial.size() > drivers::usb::kSerialBytes) {
      s->fail("a serial number of 1..16 characters");
    }
  }
  o.master_clock_hz = static_cast<std::uint32_t>(int_in(n, "master_clock_hz", o.master_clock_hz,
                                                        drivers::usb::kMinMasterClockHz,
                                                        drivers::usb::kMaxMasterClockHz));
  o.integration = drivers::Microseconds(int_in(n, "integration_us", o.integration.count(),
                                               drivers::usb::kMinIntegrationUs, 1'000'000));
  o.stream_transfers = static_cast<int>(int_in(n, "transfers", o.stream_transfers, 1, 32));
  o.control_timeout = std::chrono::milliseconds(
      int_in(n, "control_timeout_ms", o.control_timeout.count(), 1, 5000));
  o.geometry = sensor.ccd;
  o.expected_units = sensor.units.size();
  return o;
}

}  // namespace ypsrig::rig
