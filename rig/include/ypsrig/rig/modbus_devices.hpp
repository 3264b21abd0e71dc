// Builds ModbusStage / ModbusLedBank from a rig file's `stage` / `leds`
// mapping when `driver: modbus` (schema in fixtures/README.md, "Register
// maps" and "Rig files"). Used by build_rig (rig_factory.hpp).
//
// Stage keys: driver, map (a name in <fixtures>/stages or a path relative to
// the rig file), host + port (TCP) or rtu: {device, baud, parity, data_bits,
// stop_bits}, unit or units (one per axis), response_timeout_ms, axes,
// soft_limits. LED keys: driver, host + port or rtu, unit, coils: {LED: coil},
// positions (every LED of `positions` needs a coil).
// Errors: ConfigError at the offending key. No I/O happens here.
#pragma once

#include <memory>

#include "ypsrig/drivers/clock.hpp"
#include "ypsrig/drivers/modbus/modbus_led_bank.hpp"
#include "ypsrig/drivers/modbus/modbus_stage.hpp"
#include "ypsrig/rig/config/rig_file.hpp"

namespace ypsrig::rig {

drivers::modbus::ModbusStageConfig modbus_stage_config(const StageDescription& stage);
drivers::modbus::ModbusLedBankConfig modbus_led_config(const LedsDescription& leds);

std::unique_ptr<drivers::Stage> build_modbus_stage(const StageDescription& stage,
                                                   drivers::Clock& clock);
std::unique_ptr<drivers::LedBank> build_modbus_leds(const LedsDescription& leds);

}  // namespace ypsrig::rig
