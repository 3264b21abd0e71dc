#include "ypsrig/drivers/modbus/register_map.hpp"

#include <fmt/format.h>

namespace ypsrig::drivers::modbus {

std::optional<int> RegisterMap::field_index(const std::string& n) const {
  for (std::size_t i = 0; i < fields.size(); ++i)
    if (fields[i].name == n) return static_cast<int>(i);
  return std::nullopt;
}

std::optional<int> RegisterMap::bit_index(const std::string& n) const {
  for (std::size_t i = 0; i < bits.size(); ++i)
    if (bits[i].name == n) return static_cast<int>(i);
  return std::nullopt;
}

std::string RegisterMap::validate() const {
  const auto nf = static_cast<int>(fields.size());
  const auto nb = static_cast<int>(bits.size());
  for (const auto& b : bits) {
    if (b.field < 0 || b.field >= nf) return "bit '" + b.name + "' names no field";
    if (b.bit < 0 || b.bit > 15) return "bit '" + b.name + "' outside 0..15";
  }
  if (position_field < 0 || position_field >= nf) return "a position field";
  if (addressing == AxisAddressing::kStride && axis_stride <= 0) return "a positive axis_stride";
  if (max_axes < 1 || max_axes > 6) return "max_axes from 1 to 6";
  const auto check_cond = [&](const Condition& c) {
    for (const auto& t : c.terms)
      if (t.bit < 0 || t.bit >= nb) return false;
    return true;
  };
  for (const StepList* list : {&enable, &move, &home, &stop, &reset_alarm}) {
    for (const auto& s : *list) {
      for (const auto& w : s.writes) {
        if (w.field < 0 || w.field >= nf) return "a step writes no field";
        if (!is_writable(fields[static_cast<std::size_t>(w.field)].table))
          return "a step writes the read-only field '" +
                 fields[static_cast<std::size_t>(w.field)].name + "'";
      }
      if (s.kind == StepKind::kPulse && (s.bit < 0 || s.bit >= nb)) return "a pulse names no bit";
      if (!check_cond(s.until)) return "a wait names no bit";
    }
  }
  if (move.empty()) return "a move command";
  if (!check_cond(completion.started) || !check_cond(completion.done) ||
      !check_cond(completion.fault))
    return "completion conditions naming defined bits";
  if (completion.started.empty() || completion.done.empty())
    return "a completion rule with 'started' (the busy/acknowledge edge) and 'done'";
  return {};
}

}  // namespace ypsrig::drivers::modbus
