// `ypsrig track`'s input path: any text either reads as a flash table or
// raises ConfigError; and whatever numbers the text holds (NaN or infinite
// times, times going back, LED ids out of range, readings off the CCD) go
// straight into the SCAAT tracker, which must answer each with a status and a
// finite estimate whenever it claims one.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "ypsrig/rig/config/flash_table.hpp"
#include "ypsrig/solver/tracking_study.hpp"

namespace {

using namespace ypsrig;

double cell(const rig::CsvTable& t, std::size_t r, const std::string& c) {
  // Raw strtod: the hostile values the table reader would refuse.
  return std::strtod(t.text(r, c).c_str(), nullptr);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const solver::Sensor sensor = solver::paper_prototype_sensor();
  static const std::vector<solver::Vec3> grid = solver::ceiling_led_grid();
  static const rig::LedTable leds = [] {
    rig::LedTable l;
    for (std::size_t k = 0; k < grid.size(); ++k) {
      l.ids.push_back("L" + std::to_string(k));
      l.positions_world.push_back(grid[k]);
      l.index.emplace(l.ids.back(), k);
    }
    return l;
  }();
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto t = rig::CsvTable::read_string(text, "fuzz.csv", rig::flash_columns(sensor));
    try {
      (void)rig::read_flash_table(t, sensor, leds);
    } catch (const rig::ConfigError&) {
    }
    auto tracker = solver::ScaatTracker::create(sensor, grid);
    if (!tracker) std::abort();
    for (std::size_t r = 0; r < t.rows() && r < 2000; ++r) {
      solver::Flash f;
      f.t_s = cell(t, r, "t_s");
      const auto id = leds.index.find(t.text(r, "led"));
      const double led = cell(t, r, "led");
      f.led = id != leds.index.end()                        ? id->second
              : std::isfinite(led) && led >= 0 && led < 1e6 ? static_cast<std::size_t>(led)
                                                            : 999999;
      for (const char* c : {"u1", "u2", "u3"}) {
        const double u = cell(t, r, c);
        f.y_mm.push_back(sensor.ccd.y_from_u(u));
      }
      const solver::TrackUpdate u = tracker->update(f);
      if (solver::has_estimate(u.status) &&
          !(u.T_world_body.t.allFinite() && u.T_world_body.R.allFinite()))
        std::abort();
    }
  } catch (const rig::ConfigError&) {
  }
  return 0;
}
