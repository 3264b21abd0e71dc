#include "ypsrig/solver/sensor.hpp"

#include <cmath>

namespace ypsrig::solver {

std::optional<double> Sensor::reading_mm(std::size_t i, const Vec3& p_body) const {
  const auto y = units.at(i).project_mm(p_body);
  if (!y || std::abs(*y) > ccd.usable_half_length_mm()) return std::nullopt;
  return y;
}

bool Sensor::visible_on_all(const Vec3& p_body) const {
  for (std::size_t i = 0; i < units.size(); ++i)
    if (!reading_mm(i, p_body)) return false;
  return true;
}

std::vector<PhysicalUnit> nominal_y_units(const YLayout& layout) {
  std::vector<PhysicalUnit> units;
  for (double arm_deg : {270.0, 30.0, 150.0}) {
    PhysicalUnit u;
    u.theta_rad = layout.yaw0_rad + deg2rad(arm_deg);
    u.c_mm = layout.l2_mm + layout.l1_mm / 2.0;
    u.f_mm = layout.f_mm;
    u.h_mm = layout.f_mm;
    units.push_back(u);
  }
  return units;
}

Sensor sensor_from_physical(std::string name, const CcdGeometry& ccd,
                            const std::vector<PhysicalUnit>& units) {
  Sensor s{std::move(name), ccd, {}};
  for (const auto& u : units) s.units.push_back(UnitModel::from_physical(u));
  return s;
}

Sensor paper_prototype_sensor() {
  return sensor_from_physical("yps-paper", CcdGeometry::tcd1304(), nominal_y_units(YLayout{}));
}

}  // namespace ypsrig::solver
