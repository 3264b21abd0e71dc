// A sensor: N >= 3 imaging units on one body, sharing a CCD type.
//
// Body frame B per SENSOR_MODEL.md. A reading of unit i is y_i (mm) or u_i
// (pixels, via ccd); "visible" means in front of the lens and within the
// usable half-length of the CCD.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "ypsrig/solver/unit_model.hpp"

namespace ypsrig::solver {

struct Sensor {
  std::string name;
  CcdGeometry ccd;
  std::vector<UnitModel> units;

  std::size_t size() const { return units.size(); }
  // Reading of unit i (mm) if p_body is visible on it.
  std::optional<double> reading_mm(std::size_t i, const Vec3& p_body) const;
  // True when p_body is visible on every unit.
  bool visible_on_all(const Vec3& p_body) const;
};

// Parameters of the nominal "y" layout (SENSOR_MODEL.md): arms at
// yaw0 + 270°, 30°, 150°; c = l2 + l1/2; h = f.
struct YLayout {
  double f_mm = 38.0;
  double l1_mm = 29.1;   // CCD length along the arm (the paper's l1)
  double l2_mm = 40.85;  // from O_B to the CCD's inner end (the paper's l2)
  double yaw0_rad = 0;
};

std::vector<PhysicalUnit> nominal_y_units(const YLayout& layout);
// The paper's prototype (Table 1) with TCD1304 CCDs and physical unit models.
Sensor paper_prototype_sensor();
Sensor sensor_from_physical(std::string name, const CcdGeometry& ccd,
                            const std::vector<PhysicalUnit>& units);

}  // namespace ypsrig::solver
