// Long-format CSV: a fixed header; `kind` = measurement | observation.
#include <charconv>
#include <cmath>
#include <sstream>
#include <string_view>

#include "text_util.hpp"
#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {

std::string csv_text_cell(const std::string& s) {
  std::string cell = s;
  if (!s.empty() && std::string_view("=+-@\t\r").find(s[0]) != std::string_view::npos) {
    double v = 0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    const bool plain_number = ec == std::errc() && ptr == s.data() + s.size();
    if (!plain_number) cell = "'" + s;
  }
  if (cell.find_first_of(",\"\r\n") == std::string::npos) return cell;
  std::string out = "\"";
  for (const char c : cell) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

namespace {
std::string csv_optional(const std::optional<double>& v) {
  return v ? format_double(*v) : "";
}
std::string csv_number(double v) {
  return std::isnan(v) ? "" : format_double(v);
}
}  // namespace

std::string to_csv(const Record& r) {
  std::ostringstream o;
  o << "kind,dut_id,phase,attempt,name,value,unit,unit_code,min,max,equals,tolerance,"
       "marginal_band,statistic,outcome,marginal,pose_index,repeat,led,unit_index,u_px,"
       "residual_px,status,truth_x_mm,truth_y_mm,truth_z_mm,solved_x_mm,solved_y_mm,"
       "solved_z_mm\n";
  const std::string dut = csv_text_cell(r.dut_id);
  for (const auto& p : r.phases)
    for (const auto& m : p.measurements)
      o << "measurement," << dut << "," << csv_text_cell(p.name) << "," << p.attempt << ","
        << csv_text_cell(m.name) << "," << csv_number(m.measured_value) << ","
        << csv_text_cell(m.units.suffix) << "," << csv_text_cell(m.units.code) << ","
        << csv_optional(m.limits.min) << "," << csv_optional(m.limits.max) << ","
        << csv_optional(m.limits.equals) << "," << format_double(m.limits.tolerance) << ","
        << format_double(m.limits.marginal) << "," << csv_text_cell(m.statistic) << ","
        << to_string(m.outcome) << "," << (m.marginal ? 1 : 0) << ",,,,,,,,,,,,,\n";
  for (const auto& p : r.phases)
    for (const auto& s : p.poses)
      for (const auto& ob : s.observations)
        o << "observation," << dut << "," << csv_text_cell(p.name) << "," << p.attempt << ",,,px,"
          << unit_for("px").code << ",,,,,,,,," << s.index << "," << s.repeat << "," << ob.led
          << "," << ob.unit << "," << csv_number(ob.u_px) << "," << csv_number(ob.residual_px)
          << "," << csv_text_cell(ob.status) << "," << csv_number(s.truth[0]) << ","
          << csv_number(s.truth[1]) << "," << csv_number(s.truth[2]) << ","
          << csv_number(s.solved[0]) << "," << csv_number(s.solved[1]) << ","
          << csv_number(s.solved[2]) << "\n";
  return o.str();
}

}  // namespace ypsrig::reports
