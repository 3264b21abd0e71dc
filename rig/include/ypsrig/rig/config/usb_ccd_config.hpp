// The `ccd` section of a rig file for `driver: usb` (the capture board of
// drivers/usb/PROTOCOL.md), e.g.
//   ccd: {driver: usb, vid: 0x1d50, pid: 0x6130, serial: YPSB-000123}
// Keys (all but `driver` optional): vid, pid (0..0xffff; default 0x1d50:0x6130),
// serial (<= 16 ASCII characters; default: the first board found),
// master_clock_hz (800000..4000000, default 2000000), integration_us
// (10..1000000, default 5000), transfers (bulk transfers in flight while
// streaming, 1..32, default 4), control_timeout_ms (1..5000, default 200).
// The expected units and raw line layout come from the rig's nominal sensor.
// Errors: ConfigError (file:line:column, key, value, expected). No I/O.
#pragma once

#include "ypsrig/drivers/usb/usb_ccd_array.hpp"
#include "ypsrig/rig/config/yaml_reader.hpp"
#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::rig {

drivers::UsbCcdArrayOptions parse_usb_ccd(const YamlNode& ccd, const solver::Sensor& sensor);

}  // namespace ypsrig::rig
