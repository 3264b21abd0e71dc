#include "ypsrig/rig/config/flash_table.hpp"

#include <cmath>

namespace ypsrig::rig {

std::optional<double> read_reading_mm(const CsvTable& t, std::size_t row, const std::string& column,
                                      const solver::CcdGeometry& ccd) {
  const double u = t.number(row, column, true);
  if (std::isnan(u)) return std::nullopt;
  const double u_max = ccd.effective_pixels - 0.5;
  if (u < -0.5 || u > u_max)
    t.fail(row, column, "a pixel coordinate in [-0.5, " + csv_number(u_max) + "], 'nan' or empty");
  return ccd.y_from_u(u);
}

std::vector<std::string> flash_columns(const solver::Sensor& sensor) {
  std::vector<std::string> cols = {"t_s", "led"};
  for (std::size_t i = 0; i < sensor.size(); ++i) cols.push_back("u" + std::to_string(i + 1));
  return cols;
}

std::vector<solver::Flash> read_flash_table(const CsvTable& t, const solver::Sensor& sensor,
                                            const LedTable& leds) {
  const std::vector<std::string> cols = flash_columns(sensor);
  std::vector<solver::Flash> flashes;
  flashes.reserve(t.rows());
  for (std::size_t r = 0; r < t.rows(); ++r) {
    solver::Flash f;
    f.t_s = t.number(r, "t_s");
    if (!flashes.empty() && f.t_s < flashes.back().t_s)
      t.fail(r, "t_s", "a time not before the previous row's " + csv_number(flashes.back().t_s));
    const auto led = leds.index.find(t.text(r, "led"));
    if (led == leds.index.end()) t.fail(r, "led", "an LED id of the LED file");
    f.led = led->second;
    for (std::size_t i = 0; i < sensor.size(); ++i)
      f.y_mm.push_back(read_reading_mm(t, r, cols[2 + i], sensor.ccd));
    flashes.push_back(std::move(f));
  }
  return flashes;
}

}  // namespace ypsrig::rig
