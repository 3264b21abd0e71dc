#include "ypsrig/rig/modbus_devices.hpp"

#include <chrono>
#include <filesystem>

#include "ypsrig/rig/config/register_map_file.hpp"

namespace ypsrig::rig {

namespace mb = drivers::modbus;

namespace {

// The endpoint from host/port or rtu; `default_port` from the map.
std::variant<mb::TcpEndpoint, mb::RtuEndpoint> endpoint_of(const YamlNode& n, int default_port) {
  const bool tcp = n.has("host"), rtu = n.has("rtu");
  if (tcp == rtu) n.fail("exactly one of 'host' (Modbus TCP) or 'rtu' (Modbus RTU)");
  if (tcp) {
    mb::TcpEndpoint e;
    e.host = n.get_string("host");
    const long long port = n.get_int("port", default_port);
    if (port < 1 || port > 65535) n.at("port").fail("a TCP port from 1 to 65535");
    e.port = static_cast<int>(port);
    return e;
  }
  const YamlNode r = n.at("rtu");
  r.expect_keys({"device", "baud", "parity", "data_bits", "stop_bits"});
  mb::RtuEndpoint e;
  e.device = r.get_string("device");
  e.baud = static_cast<int>(r.get_int("baud", e.baud));
  const std::string parity = r.get_string("parity", "E");
  if (parity != "N" && parity != "E" && parity != "O") r.at("parity").fail("N, E or O");
  e.parity = parity[0];
  e.data_bits = static_cast<int>(r.get_int("data_bits", 8));
  e.stop_bits = static_cast<int>(r.get_int("stop_bits", 1));
  return e;
}

int unit_id(const YamlNode& n) {
  const long long u = n.as_int("a unit id from 0 to 247");
  if (u < 0 || u > 247) n.fail("a unit id from 0 to 247");
  return static_cast<int>(u);
}

}  // namespace

mb::ModbusStageConfig modbus_stage_config(const StageDescription& stage) {
  const YamlNode n = *stage.node;
  n.expect_keys({"driver", "map", "host", "port", "rtu", "unit", "units", "response_timeout_ms",
                 "axes", "soft_limits", "home"});
  const std::filesystem::path dir = std::filesystem::path(n.file()).parent_path();
  const YamlNode map_key = n.at("map");
  std::string map_path = map_key.as_string("a register map name or file");
  map_path = map_path.find('/') == std::string::npos && !map_path.ends_with(".yaml")
                 ? resolve_register_map_path(map_path, (dir.parent_path()).string())
                 : (dir / map_path).string();
  if (!std::filesystem::exists(map_path))
    map_key.fail("an existing register map (" + map_path + ")");
  mb::ModbusStageConfig c;
  c.map = load_register_map_file(map_path);
  if (static_cast<int>(stage.axes.size()) > c.map.max_axes)
    n.at("axes").fail("at most " + std::to_string(c.map.max_axes) + " axes for map " + c.map.name);
  c.link = mb::link_config_for(c.map, endpoint_of(n, c.map.transport.port), "stage");
  if (auto t = n.find("response_timeout_ms")) {
    const long long ms = t->as_int("a timeout in ms from 1 to 60000");
    if (ms < 1 || ms > 60000) t->fail("a timeout in ms from 1 to 60000");
    c.link.response_timeout = std::chrono::milliseconds(ms);
  }
  if (n.has("unit") && n.has("units")) n.fail("one of 'unit' or 'units'");
  if (auto u = n.find("unit")) c.map.transport.unit = unit_id(*u);
  if (auto us = n.find("units")) {
    for (const auto& item : us->items()) c.units.push_back(unit_id(item));
    if (c.units.size() != stage.axes.size()) us->fail("one unit id per axis");
  }
  c.axes = stage.axes;
  c.soft_limits = stage.soft_limits;
  c.home = stage.home;
  c.name = "modbus stage " + c.link.endpoint_text();
  return c;
}

solver::StageMotion modbus_stage_motion(const mb::ModbusStageConfig& c) {
  solver::StageMotion m;
  m.axes.resize(static_cast<std::size_t>(drivers::kAxisKindCount));  // absent axes never travel
  const auto& mo = c.map.motion;
  const double accel = 2.0 * mo.accel * mo.decel / (mo.accel + mo.decel);
  for (drivers::AxisKind a : c.axes) {
    const double k = drivers::is_prismatic(a) ? 1.0 : 1.0 / drivers::kDegPerRad;  // map deg -> rad
    auto& out = m.axes[static_cast<std::size_t>(drivers::index_of(a))];
    out.max_velocity = mo.speed * k;
    out.max_acceleration = accel * k;
    out.settle_s = std::chrono::duration<double>(mo.settle).count();
  }
  return m;
}

mb::ModbusLedBankConfig modbus_led_config(const LedsDescription& leds) {
  const YamlNode n = *leds.node;
  n.expect_keys(
      {"driver", "host", "port", "rtu", "unit", "coils", "positions", "response_timeout_ms"});
  mb::ModbusLedBankConfig c;
  c.link.endpoint = endpoint_of(n, 502);
  c.link.device = "leds";
  if (auto t = n.find("response_timeout_ms")) {
    const long long ms = t->as_int("a timeout in ms from 1 to 60000");
    if (ms < 1 || ms > 60000) t->fail("a timeout in ms from 1 to 60000");
    c.link.response_timeout = std::chrono::milliseconds(ms);
  }
  c.unit = n.has("unit") ? unit_id(n.at("unit")) : 1;
  const YamlNode coils = n.at("coils");
  for (const auto& led : leds.leds) {
    auto coil = coils.find(led.name);
    if (!coil) coils.fail("a coil for every LED (missing: " + led.name + ")");
    const long long a = coil->as_int("a coil address from 0 to 65535");
    if (a < 0 || a > 65535) coil->fail("a coil address from 0 to 65535");
    c.coils.push_back(static_cast<int>(a));
    c.names.push_back(led.name);
  }
  if (coils.entries().size() != leds.leds.size())
    coils.fail("one coil per LED of 'positions' and no others");
  c.name = "modbus leds " + c.link.endpoint_text();
  return c;
}

std::unique_ptr<drivers::Stage> build_modbus_stage(const StageDescription& stage,
                                                   drivers::Clock& clock) {
  return std::make_unique<mb::ModbusStage>(modbus_stage_config(stage), clock);
}

std::unique_ptr<drivers::LedBank> build_modbus_leds(const LedsDescription& leds) {
  return std::make_unique<mb::ModbusLedBank>(modbus_led_config(leds));
}

}  // namespace ypsrig::rig
