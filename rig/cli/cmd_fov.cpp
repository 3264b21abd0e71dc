// `ypsrig fov --sensor SENSOR --heights FROM:TO:STEP [-o CSV] [--boundary CSV]`
//
// The measurable region per LED height (the paper's Fig. 6): a level sensor at
// the world origin, LEDs in the plane Z = height above its body origin; the
// region of LED positions seen by every unit is an exact convex polygon.
// Columns are documented in the command's --help. Exit 2 on bad input.
#include <charconv>
#include <cmath>
#include <memory>

#include "cli.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/config/sensor_file.hpp"
#include "ypsrig/solver/fov.hpp"

namespace ypsrig::cli {

namespace {

struct FovOptions {
  std::string sensor, heights, out = "-", boundary;
};

constexpr long kMaxHeights = 100000;  // a typo like 0:8000:0.001 should not run for minutes

std::vector<double> parse_heights(const std::string& spec) {
  const std::string expected = "FROM:TO:STEP in mm with FROM <= TO and STEP > 0 (at most " +
                               std::to_string(kMaxHeights) + " heights), e.g. 500:4000:250";
  auto bad = [&] { return rig::ConfigError({"command line", 0, 0}, "--heights", spec, expected); };
  double v[3];
  std::size_t pos = 0;
  for (int k = 0; k < 3; ++k) {
    const std::size_t end = k < 2 ? spec.find(':', pos) : spec.size();
    if (end == std::string::npos) throw bad();
    const char* first = spec.data() + pos;
    const char* last = spec.data() + end;
    const auto res = std::from_chars(first, last, v[k]);
    if (res.ec != std::errc() || res.ptr != last || !std::isfinite(v[k])) throw bad();
    pos = end + 1;
  }
  if (!(v[2] > 0) || !(v[0] <= v[1]) || (v[1] - v[0]) / v[2] > kMaxHeights) throw bad();
  std::vector<double> h;
  const auto n = static_cast<long>(std::floor((v[1] - v[0]) / v[2] + 1e-9));
  for (long k = 0; k <= n; ++k) h.push_back(v[0] + static_cast<double>(k) * v[2]);
  return h;
}

int run_fov(const FovOptions& o) {
  const std::vector<double> heights = parse_heights(o.heights);
  const solver::Sensor sensor = rig::load_sensor_file(o.sensor);
  const solver::FieldOfView fov(sensor);
  rig::AtomicOutput out(o.out);
  std::unique_ptr<rig::AtomicOutput> bnd;
  if (!o.boundary.empty()) {
    bnd = std::make_unique<rig::AtomicOutput>(o.boundary);
    bnd->stream() << "height_mm,vertex,x_mm,y_mm\n";
  }
  std::ostream& s = out.stream();
  s << "height_mm,area_mm2,n_vertices,centroid_x_mm,centroid_y_mm,inscribed_radius_mm,"
       "bounding_radius_mm,x_min_mm,x_max_mm,y_min_mm,y_max_mm,status\n";
  using rig::csv_number;
  for (double h : heights) {
    const solver::MeasurableRegion r = solver::measurable_region_level(fov, h);
    const char* status = r.empty() ? "empty" : (r.bounded ? "ok" : "unbounded");
    s << csv_number(h) << "," << csv_number(r.area_mm2) << "," << r.boundary.size() << ","
      << csv_number(r.centroid.x()) << "," << csv_number(r.centroid.y()) << ","
      << csv_number(r.inscribed_radius_mm) << "," << csv_number(r.bounding_radius_mm) << ","
      << csv_number(r.min.x()) << "," << csv_number(r.max.x()) << "," << csv_number(r.min.y())
      << "," << csv_number(r.max.y()) << "," << status << "\n";
    if (bnd)
      for (std::size_t k = 0; k < r.boundary.size(); ++k)
        bnd->stream() << csv_number(h) << "," << k << "," << csv_number(r.boundary[k].x()) << ","
                      << csv_number(r.boundary[k].y()) << "\n";
  }
  if (bnd) bnd->commit();
  out.commit();
  return kExitPass;
}

}  // namespace

void add_fov_command(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<FovOptions>();
  auto* cmd = app.add_subcommand(
      "fov", "Measurable region per LED height for a level sensor (the paper's Fig. 6)");
  cmd->footer(
      "A level sensor sits at the world origin; LEDs lie in the plane Z = height_mm above its\n"
      "body origin. The region of LED positions visible on every unit is a convex polygon,\n"
      "computed exactly. Output CSV, one row per height:\n"
      "  height_mm            LED plane height above the body origin (mm)\n"
      "  area_mm2             area of the region (mm^2; 0 when empty)\n"
      "  n_vertices           corners of the polygon (3 = triangle, 6 = hexagon for a Y)\n"
      "  centroid_x_mm, centroid_y_mm   its centroid (mm)\n"
      "  inscribed_radius_mm  every LED within this horizontal distance of the sensor's axis\n"
      "                       is visible (0 when the axis point itself is not)\n"
      "  bounding_radius_mm   no LED farther than this from the axis is visible\n"
      "  x_min_mm .. y_max_mm the region's bounding box (mm; nan when empty)\n"
      "  status               ok, empty (nothing visible at this height) or unbounded (the\n"
      "                       region reached the 100 m clipping square: a degenerate sensor)\n"
      "--boundary CSV: height_mm,vertex,x_mm,y_mm, the polygon's corners counter-clockwise.");
  cmd->add_option("--sensor", o->sensor, "sensor file (fixtures/sensors/*.yaml)")->required();
  cmd->add_option("--heights", o->heights, "FROM:TO:STEP, LED heights in mm, e.g. 500:4000:250")
      ->required();
  cmd->add_option("-o,--output", o->out, "CSV to write (default: stdout)");
  cmd->add_option("--boundary", o->boundary, "also write each region's corners to this CSV");
  cmd->callback([o, &exit_code] { exit_code = guarded([&] { return run_fov(*o); }); });
}

}  // namespace ypsrig::cli
