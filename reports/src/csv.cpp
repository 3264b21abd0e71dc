// Long-format CSV: a fixed header; `kind` = measurement | observation.
#include <cmath>
#include <sstream>

#include "text_util.hpp"
#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {

namespace {
std::string opt(const std::optional<double>& v) {
  return v ? format_double(*v) : "";
}
std::string num(double v) {
  return std::isnan(v) ? "" : format_double(v);
}
}  // namespace

std::string to_csv(const Record& r) {
  using detail::csv_field;
  std::ostringstream o;
  o << "kind,dut_id,phase,attempt,name,value,unit,unit_code,min,max,equals,tolerance,"
       "marginal_band,statistic,outcome,marginal,pose_index,repeat,led,unit_index,u_px,"
       "residual_px,status,truth_x_mm,truth_y_mm,truth_z_mm,solved_x_mm,solved_y_mm,"
       "solved_z_mm\n";
  const std::string dut = csv_field(r.dut_id);
  for (const auto& p : r.phases)
    for (const auto& m : p.measurements)
      o << "measurement," << dut << "," << csv_field(p.name) << "," << p.attempt << ","
        << csv_field(m.name) << "," << num(m.measured_value) << "," << csv_field(m.units.suffix)
        << "," << csv_field(m.units.code) << "," << opt(m.limits.min) << "," << opt(m.limits.max)
        << "," << opt(m.limits.equals) << "," << format_double(m.limits.tolerance) << ","
        << format_double(m.limits.marginal) << "," << csv_field(m.statistic) << ","
        << to_string(m.outcome) << "," << (m.marginal ? 1 : 0) << ",,,,,,,,,,,,,\n";
  for (const auto& p : r.phases)
    for (const auto& s : p.poses)
      for (const auto& ob : s.observations)
        o << "observation," << dut << "," << csv_field(p.name) << "," << p.attempt << ",,,px,"
          << unit_for("px").code << ",,,,,,,,," << s.index << "," << s.repeat << "," << ob.led
          << "," << ob.unit << "," << num(ob.u_px) << "," << num(ob.residual_px) << ","
          << csv_field(ob.status) << "," << num(s.truth[0]) << "," << num(s.truth[1]) << ","
          << num(s.truth[2]) << "," << num(s.solved[0]) << "," << num(s.solved[1]) << ","
          << num(s.solved[2]) << "\n";
  return o.str();
}

}  // namespace ypsrig::reports
