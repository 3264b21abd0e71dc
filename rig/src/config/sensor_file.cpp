#include "ypsrig/rig/config/sensor_file.hpp"

#include "ypsrig/rig/config/file_kind.hpp"

namespace ypsrig::rig {

using solver::deg2rad;

solver::CcdGeometry parse_ccd(const YamlNode& n) {
  solver::CcdGeometry ccd = solver::CcdGeometry::tcd1304();
  n.expect_keys({"type", "pixels", "pitch_mm", "raw_elements", "leading_elements", "shielded"});
  if (auto t = n.find("type"); t && t->as_string() != "tcd1304")
    t->fail("'tcd1304' (or omit type)");
  if (auto p = n.find("pixels")) {
    const auto v = p->as_int("a pixel count from 16 to 65536");
    if (v < 16 || v > 65536) p->fail("a pixel count from 16 to 65536");
    ccd.effective_pixels = static_cast<int>(v);
  }
  ccd.pitch_mm = n.get_double("pitch_mm", ccd.pitch_mm, "a pixel pitch in mm");
  if (!(ccd.pitch_mm > 0 && ccd.pitch_mm < 1)) n.at("pitch_mm").fail("a pitch in mm in (0, 1)");
  ccd.raw_elements = static_cast<int>(n.get_int("raw_elements", ccd.raw_elements));
  ccd.leading_elements = static_cast<int>(n.get_int("leading_elements", ccd.leading_elements));
  if (auto s = n.find("shielded")) {
    const auto v = s->as_doubles(2, "[first, last] raw element indices");
    ccd.shielded_first = static_cast<int>(v[0]);
    ccd.shielded_last = static_cast<int>(v[1]);
  }
  if (ccd.leading_elements + ccd.effective_pixels > ccd.raw_elements || ccd.shielded_first < 0 ||
      ccd.shielded_last < ccd.shielded_first || ccd.shielded_last >= ccd.leading_elements)
    n.fail("leading + pixels <= raw_elements and shielded elements inside the leading ones");
  return ccd;
}

solver::PhysicalUnit parse_physical_unit(const YamlNode& n) {
  n.expect_keys(
      {"theta_deg", "c_mm", "f_mm", "h_mm", "y0_mm", "alpha_deg", "beta_deg", "k3_per_mm2"});
  solver::PhysicalUnit u;
  u.theta_rad = deg2rad(n.get_double("theta_deg", "the arm azimuth in degrees"));
  u.c_mm = n.get_double("c_mm", "the CCD centre's radius in mm");
  u.f_mm = n.get_double("f_mm", "the lens-to-CCD distance in mm");
  if (!(u.f_mm > 0)) n.at("f_mm").fail("a positive distance in mm");
  u.h_mm = n.get_double("h_mm", u.f_mm, "the lens height in mm");
  u.y0_mm = n.get_double("y0_mm", 0.0, "the principal-point offset in mm");
  u.alpha_rad = deg2rad(n.get_double("alpha_deg", 0.0, "a tilt in degrees"));
  u.beta_rad = deg2rad(n.get_double("beta_deg", 0.0, "a tilt in degrees"));
  u.k3_per_mm2 = n.get_double("k3_per_mm2", 0.0, "a cubic distortion in 1/mm^2");
  return u;
}

solver::Sensor parse_sensor(const YamlNode& n) {
  expect_file_kind(n, FileKind::kSensor);
  n.expect_keys({"sensor", "type", "ccd", "margin_px", "layout", "units"});
  solver::Sensor s;
  s.name = n.get_string("sensor", "unnamed");
  if (auto t = n.find("type"); t && t->as_string() != "yps") t->fail("'yps'");
  s.ccd = n.has("ccd") ? parse_ccd(n.at("ccd")) : solver::CcdGeometry::tcd1304();
  s.ccd.margin_px = n.get_double("margin_px", 0.0, "a pixel margin >= 0");
  if (s.ccd.margin_px < 0 || s.ccd.margin_px * 2 >= s.ccd.effective_pixels)
    n.at("margin_px").fail("a margin >= 0 and below half the pixel count");

  const bool has_layout = n.has("layout"), has_units = n.has("units");
  if (has_layout == has_units) n.fail("exactly one of 'layout' or 'units'");
  std::vector<solver::PhysicalUnit> units;
  if (has_layout) {
    const YamlNode l = n.at("layout");
    l.expect_keys({"type", "f_mm", "l1_mm", "l2_mm", "yaw0_deg"});
    if (l.get_string("type") != "y") l.at("type").fail("'y' (the only nominal layout)");
    solver::YLayout y;
    y.f_mm = l.get_double("f_mm", y.f_mm, "a focal distance in mm");
    y.l1_mm = l.get_double("l1_mm", y.l1_mm, "a CCD length in mm");
    y.l2_mm = l.get_double("l2_mm", y.l2_mm, "a distance in mm");
    y.yaw0_rad = deg2rad(l.get_double("yaw0_deg", 0.0, "an angle in degrees"));
    if (!(y.f_mm > 0)) l.at("f_mm").fail("a positive distance in mm");
    units = solver::nominal_y_units(y);
  } else {
    for (const auto& item : n.at("units").items()) units.push_back(parse_physical_unit(item));
    if (units.size() < 3) n.at("units").fail("a list of at least 3 units");
  }
  return solver::sensor_from_physical(s.name, s.ccd, units);
}

solver::Sensor load_sensor_file(const std::string& path) {
  return parse_sensor(YamlNode::load_file(path));
}

}  // namespace ypsrig::rig
