#include "ypsrig/drivers/modbus/modbus_led_bank.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <stdexcept>

namespace ypsrig::drivers::modbus {

ModbusLedBank::ModbusLedBank(ModbusLedBankConfig config)
    : config_(std::move(config)), link_(config_.link) {
  if (config_.coils.empty() || config_.coils.size() != config_.names.size())
    throw std::invalid_argument(config_.name + ": one coil and one name per LED expected");
  first_ = config_.coils.front();
  contiguous_ = true;
  for (std::size_t i = 0; i < config_.coils.size(); ++i) {
    if (config_.coils[i] < 0 || config_.coils[i] > 65535)
      throw std::invalid_argument(config_.name + ": coil address outside 0..65535");
    contiguous_ = contiguous_ && config_.coils[i] == first_ + static_cast<int>(i);
  }
}

Result<void> ModbusLedBank::on_configure() {
  if (auto r = link_.connect(); !r) return r;
  if (auto s = read_coils(); !s) {
    link_.close();
    return fail(s.error());
  }
  return {};
}

Result<void> ModbusLedBank::on_activate() {
  return write_pattern(std::nullopt);
}

Result<void> ModbusLedBank::on_deactivate() {
  return write_pattern(std::nullopt);
}

Result<void> ModbusLedBank::on_cleanup() {
  link_.close();
  return {};
}

Result<void> ModbusLedBank::write_pattern(std::optional<std::size_t> on) {
  // A late reply is resynchronised and retried by the link (coil states
  // are idempotent); a module that stays silent fails after its retries.
  const auto write = [this](int address, const std::vector<bool>& bits) {
    return link_.write_bits(config_.unit, address, bits);
  };
  if (contiguous_) {
    std::vector<bool> bits(config_.coils.size(), false);
    if (on) bits[*on] = true;
    return write(first_, bits);
  }
  for (std::size_t i = 0; i < config_.coils.size(); ++i) {
    if (on && i == *on) continue;
    if (auto r = write(config_.coils[i], {false}); !r) return r;
  }
  if (!on) return {};
  return write(config_.coils[*on], {true});
}

Result<void> ModbusLedBank::set_only(std::size_t index) {
  if (state() != LifecycleState::kActive)
    return fail(state_error(config_.name, "set_only", state(), "active"));
  if (index >= config_.coils.size())
    return fail(Error{ErrorCode::kInvalidArgument,
                      fmt::format("LED index {} outside 0..{}", index, config_.coils.size() - 1),
                      false, config_.name, "set_only"});
  return write_pattern(index);
}

Result<void> ModbusLedBank::all_off() {
  if (state() != LifecycleState::kActive)
    return fail(state_error(config_.name, "all_off", state(), "active"));
  return write_pattern(std::nullopt);
}

Result<std::vector<bool>> ModbusLedBank::read_states() {
  if (state() == LifecycleState::kUnconfigured)
    return fail(state_error(config_.name, "read_states", state(), "configured or active"));
  return read_coils();
}

Result<std::vector<bool>> ModbusLedBank::read_coils() {
  const auto [lo, hi] = std::minmax_element(config_.coils.begin(), config_.coils.end());
  auto bits = link_.read_bits(Table::kCoil, config_.unit, *lo, *hi - *lo + 1);
  if (!bits) return fail(bits.error());
  std::vector<bool> out;
  for (int c : config_.coils) out.push_back((*bits)[static_cast<std::size_t>(c - *lo)]);
  return out;
}

}  // namespace ypsrig::drivers::modbus
