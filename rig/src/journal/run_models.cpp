#include "ypsrig/rig/journal/run_models.hpp"

#include <Eigen/Geometry>
#include <filesystem>

#include "ypsrig/foundation/digest.hpp"

namespace ypsrig::rig::journal {

namespace {

std::vector<solver::ParameterEstimate> parameters(const solver::UnitModel& u) {
  constexpr double kNoSigma = std::numeric_limits<double>::quiet_NaN();  // not written
  std::vector<solver::ParameterEstimate> v;
  if (u.kind() == solver::UnitModelKind::kPhysical && u.physical()) {
    const auto& p = *u.physical();
    v = {{"theta_deg", solver::rad2deg(p.theta_rad), kNoSigma, "deg"},
         {"c_mm", p.c_mm, kNoSigma, "mm"},
         {"f_mm", p.f_mm, kNoSigma, "mm"},
         {"h_mm", p.h_mm, kNoSigma, "mm"},
         {"y0_mm", p.y0_mm, kNoSigma, "mm"},
         {"alpha_deg", solver::rad2deg(p.alpha_rad), kNoSigma, "deg"},
         {"beta_deg", solver::rad2deg(p.beta_rad), kNoSigma, "deg"},
         {"k3_per_mm2", p.k3_per_mm2, kNoSigma, "1/mm^2"}};
  } else if (u.kind() == solver::UnitModelKind::kLcoef4 && u.lcoef4()) {
    for (int k = 0; k < 4; ++k)
      v.push_back({"L" + std::to_string(k + 1), u.lcoef4()->L[k], kNoSigma, "1"});
    v.push_back({"f_mm", u.lcoef4()->f_mm, kNoSigma, "mm"});
  } else {
    for (int k = 0; k < 7; ++k)
      v.push_back({"L" + std::to_string(k + 1), u.linear().L[k], kNoSigma, "1"});
  }
  return v;
}

}  // namespace

CalibrationFile uncalibrated_file(const solver::Sensor& sensor) {
  CalibrationFile f;
  f.sensor = sensor;
  f.model = sensor.units.empty() ? solver::UnitModelKind::kPhysical : sensor.units[0].kind();
  for (const auto& u : sensor.units) f.units.push_back({u, 0.0, parameters(u), 0, {}, {}, {}});
  return f;
}

SensorModelRecord rig_sensor_record(const solver::Sensor& sensor, const std::string& path,
                                    const std::string& sha256) {
  SensorModelRecord m;
  m.source = "rig";
  m.path = path;
  m.sha256 = sha256;
  const auto f = uncalibrated_file(sensor);
  m.model = solver::to_string(f.model);
  m.sensor_text = calibration_file_text(f);
  return m;
}

SensorModelRecord calibration_file_record(const CalibrationFile& file, const std::string& path,
                                          const std::string& sha256) {
  SensorModelRecord m;
  m.source = "calibration";
  m.path = path;
  m.sha256 = sha256;
  m.created_utc = file.created;
  m.model = solver::to_string(file.model);
  m.points = file.source_points;
  m.design_verdict = solver::to_string(file.design.verdict);
  m.design_message = file.design.message;
  m.sensor_text = calibration_file_text(file);
  return m;
}

SensorModelRecord calibrate_step_record(const solver::SensorCalibration& cal,
                                        const std::string& step, int attempt, bool joint,
                                        const std::string& written, const std::string& created) {
  SensorModelRecord m;
  m.source = "calibrate";
  m.step = step;
  m.attempt = attempt;
  m.path = written;
  m.created_utc = created;
  m.model = solver::to_string(cal.kind);
  m.points = cal.points;
  m.design_verdict = solver::to_string(cal.design.verdict);
  m.design_message = cal.design.message;
  m.joint_mount_base = joint;
  m.sensor_text = calibration_file_text(make_calibration_file(cal, "step " + step, "", created));
  return m;
}

CalibrationFile parse_sensor_text(const std::string& text) {
  return parse_calibration_file(YamlNode::load_string(text, "journal sensor_models"));
}

PoseValues pose_values(const solver::Rigid& T) {
  Eigen::Quaterniond q(T.R);
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return {T.t.x(), T.t.y(), T.t.z(), q.w(), q.x(), q.y(), q.z()};
}

solver::Rigid rigid(const PoseValues& v) {
  solver::Rigid T;
  T.t = {v[0], v[1], v[2]};
  T.R = Eigen::Quaterniond(v[3], v[4], v[5], v[6]).normalized().toRotationMatrix();
  return T;
}

PlacementRecord placement_record(const std::string& source, const std::string& step, int attempt,
                                 const solver::Rigid& T_flange_body,
                                 const solver::Rigid& T_world_base, double rms_mm) {
  PlacementRecord p;
  p.source = source;
  p.step = step;
  p.attempt = attempt;
  p.mount = pose_values(T_flange_body);
  p.base = pose_values(T_world_base);
  p.rms_mm = rms_mm;
  return p;
}

AttachmentRecord file_attachment(const std::string& name, const std::string& path,
                                 const std::string& mimetype) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const auto full = fs::absolute(path, ec);
  const std::string where = ec ? path : full.lexically_normal().string();
  const auto size = fs::file_size(path, ec);
  const auto sha = ypsrig::sha256_file(path);
  return {name, where, mimetype, sha ? *sha : "", ec ? -1 : static_cast<std::int64_t>(size)};
}

}  // namespace ypsrig::rig::journal
