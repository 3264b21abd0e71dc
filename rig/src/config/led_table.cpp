#include "ypsrig/rig/config/led_table.hpp"

namespace ypsrig::rig {

LedTable read_led_table(const CsvTable& t) {
  LedTable leds;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    const std::string& id = t.text(r, "led");
    if (id.empty()) t.fail(r, "led", "a non-empty LED id");
    const solver::Vec3 p(t.number(r, "X"), t.number(r, "Y"), t.number(r, "Z"));
    if (!leds.index.emplace(id, leds.ids.size()).second)
      t.fail(r, "led", "an LED id not listed before");
    leds.ids.push_back(id);
    leds.positions_world.push_back(p);
  }
  return leds;
}

LedTable read_led_file(const std::string& path) {
  return read_led_table(read_led_csv(path));
}

}  // namespace ypsrig::rig
