// ModbusLedBank — a LedBank (led_bank.hpp) on the coils of a Modbus
// digital-output module, through ModbusLink.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/drivers/led_bank.hpp"
#include "ypsrig/drivers/modbus/modbus_link.hpp"

namespace ypsrig::drivers::modbus {

struct ModbusLedBankConfig {
  LinkConfig link;
  int unit = 1;
  std::vector<int> coils;          // coil address per LED, in rig-file order
  std::vector<std::string> names;  // same size
  std::string name = "modbus leds";
};

// ModbusLedBank — LEDs on the coils of a digital-output module. set_only()
// is one fc15 write when the coils are contiguous (the module switches them
// together), else "others off, then this one on". A coil write that times out
// is resynchronised and retried by the link (states are idempotent). Errors as
// LedBank, with the link's context. Thread-compatible.
class ModbusLedBank final : public LedBank {
 public:
  // No I/O. Throws std::invalid_argument on an inconsistent config.
  explicit ModbusLedBank(ModbusLedBankConfig config);
  std::string name() const override { return config_.name; }
  std::size_t size() const override { return config_.coils.size(); }
  const std::vector<std::string>& led_names() const override { return config_.names; }
  Result<void> set_only(std::size_t index) override;
  Result<void> all_off() override;
  Result<std::vector<bool>> read_states() override;
  std::vector<std::string> take_recovered_faults() override { return link_.take_recovered(); }
  const ModbusLink& link() const { return link_; }

 private:
  Result<void> on_configure() override;
  Result<void> on_activate() override;
  Result<void> on_deactivate() override;
  Result<void> on_cleanup() override;
  Result<void> write_pattern(std::optional<std::size_t> on);
  Result<std::vector<bool>> read_coils();  // any state; the link must be up
  ModbusLedBankConfig config_;
  ModbusLink link_;
  int first_ = 0;
  bool contiguous_ = false;
};

}  // namespace ypsrig::drivers::modbus
