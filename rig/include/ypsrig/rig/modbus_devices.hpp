// Builds ModbusStage / ModbusLedBank from a rig file's `stage` / `leds`
// mapping when `driver: modbus` (schema in fixtures/README.md, "Register
// maps" and "Rig files"). Used by build_rig (rig_factory.hpp).
//
// Stage keys: driver, map (a name in <fixtures>/stages or a path relative to
// the rig file), host + port (TCP) or rtu: {device, baud, parity, data_bits,
// stop_bits}, unit or units (one per axis), response_timeout_ms, axes,
// soft_limits, home. LED keys: driver, host + port or rtu, unit, coils: {LED: coil},
// positions (every LED of `positions` needs a coil).
// Errors: ConfigError at the offending key. No I/O happens here.
#pragma once

#include <memory>

#include "ypsrig/drivers/clock.hpp"
#include "ypsrig/drivers/modbus/modbus_led_bank.hpp"
#include "ypsrig/drivers/modbus/modbus_stage.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/solver/motion_time.hpp"

namespace ypsrig::rig {

drivers::modbus::ModbusStageConfig modbus_stage_config(const StageDescription& stage);
drivers::modbus::ModbusLedBankConfig modbus_led_config(const LedsDescription& leds);

// The motion every move of the stage commands (the map's `motion`: one speed,
// acceleration and deceleration for every axis, degrees for revolute axes;
// its settle after `done`), one entry per procedure axis, for ordering poses.
// Acceleration and deceleration enter as their harmonic mean 2ad/(a+d),
// which gives the asymmetric trapezoid's time exactly. No ringing term: the
// drive's in-position report ends a move. A map whose move does not write
// $speed leaves the drive's own preset in charge: the times are then the
// map's estimate.
solver::StageMotion modbus_stage_motion(const drivers::modbus::ModbusStageConfig& c);

std::unique_ptr<drivers::Stage> build_modbus_stage(const StageDescription& stage,
                                                   drivers::Clock& clock);
std::unique_ptr<drivers::LedBank> build_modbus_leds(const LedsDescription& leds);

}  // namespace ypsrig::rig
