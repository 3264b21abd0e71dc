#include "ypsrig/rig/report_loader.hpp"

#include <cmath>
#include <filesystem>
#include <map>

#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::rig {

namespace {

namespace fs = std::filesystem;
using reports::kNaN;

void collect_groups(const std::vector<procedure::Step>& steps, const std::string& group,
                    std::map<std::string, std::string>& out) {
  for (const auto& s : steps) {
    out[s.name] = group;
    if (const auto* g = std::get_if<procedure::GroupStep>(&s.body))
      collect_groups(g->steps, group + "." + s.name, out);
  }
}

std::map<std::string, std::string> step_groups(const std::string& path) {
  std::map<std::string, std::string> out;
  if (path.empty() || !fs::exists(path)) return out;
  try {
    const auto parsed = procedure::parse_procedure_file(path);
    if (!parsed.errors.empty()) return out;
    collect_groups(parsed.procedure.setup, "setup", out);
    collect_groups(parsed.procedure.main, "main", out);
    collect_groups(parsed.procedure.teardown, "teardown", out);
  } catch (const std::exception&) {
    out.clear();  // best effort: the report still renders without groups
  }
  return out;
}

std::vector<reports::UnitModelInfo> unit_infos(const solver::Sensor& s) {
  std::vector<reports::UnitModelInfo> v;
  for (std::size_t i = 0; i < s.units.size(); ++i) {
    const auto& u = s.units[i];
    reports::UnitModelInfo info;
    info.name = "unit " + std::to_string(i + 1);
    info.model = solver::to_string(u.kind());
    if (u.kind() == solver::UnitModelKind::kPhysical && u.physical()) {
      const auto& p = *u.physical();
      info.parameters = {{"theta_deg", solver::rad2deg(p.theta_rad)},
                         {"c_mm", p.c_mm},
                         {"f_mm", p.f_mm},
                         {"h_mm", p.h_mm},
                         {"y0_mm", p.y0_mm},
                         {"alpha_deg", solver::rad2deg(p.alpha_rad)},
                         {"beta_deg", solver::rad2deg(p.beta_rad)},
                         {"k3_per_mm2", p.k3_per_mm2}};
    } else if (u.kind() == solver::UnitModelKind::kLcoef4 && u.lcoef4()) {
      for (int k = 0; k < 4; ++k) info.parameters["L" + std::to_string(k + 1)] = u.lcoef4()->L[k];
      info.parameters["f_mm"] = u.lcoef4()->f_mm;
    } else {
      for (int k = 0; k < 7; ++k) info.parameters["L" + std::to_string(k + 1)] = u.linear().L[k];
    }
    v.push_back(info);
  }
  return v;
}

// observed - predicted u (px) of every observation, at the solved pose.
void add_residuals(reports::PoseSample& p, const solver::Sensor& sensor,
                   const std::vector<solver::Vec3>& leds) {
  if (!std::isfinite(p.solved[0]) || !std::isfinite(p.solved[3])) return;
  solver::Rigid T_world_body;
  T_world_body.t = {p.solved[0], p.solved[1], p.solved[2]};
  T_world_body.R = solver::Quat(p.solved[3], p.solved[4], p.solved[5], p.solved[6])
                       .normalized()
                       .toRotationMatrix();
  const solver::Rigid T_body_world = T_world_body.inverse();
  for (auto& o : p.observations) {
    if (!std::isfinite(o.u_px) || o.led < 0 || static_cast<std::size_t>(o.led) >= leds.size() ||
        o.unit < 0 || static_cast<std::size_t>(o.unit) >= sensor.size())
      continue;
    const auto y = sensor.reading_mm(static_cast<std::size_t>(o.unit),
                                     T_body_world.apply(leds[static_cast<std::size_t>(o.led)]));
    if (y) o.residual_px = o.u_px - sensor.ccd.u_from_y(*y);
  }
}

std::string file_sha(const std::string& path) {
  if (path.empty()) return "";
  const auto h = journal::sha256_file(path);
  return h ? *h : "";
}

}  // namespace

reports::Outcome to_report_outcome(journal::Outcome o) {
  switch (o) {
    case journal::Outcome::kPass:
      return reports::Outcome::kPass;
    case journal::Outcome::kFail:
      return reports::Outcome::kFail;
    case journal::Outcome::kError:
      return reports::Outcome::kError;
    case journal::Outcome::kAborted:
      return reports::Outcome::kAborted;
    case journal::Outcome::kRunning:
      return reports::Outcome::kRunning;
  }
  return reports::Outcome::kUnset;
}

Result<reports::Record> load_record(journal::Journal& j, journal::RunId run,
                                    const RecordLoadOptions& options) {
  auto summary = j.run(run);
  if (!summary) return fail(summary.error());
  auto steps = j.steps(run);
  if (!steps) return fail(steps.error());
  auto measurements = j.measurements(run);
  if (!measurements) return fail(measurements.error());

  const auto& id = summary->identity;
  reports::Record r;
  r.dut_id = id.serial;
  r.station_id = id.station;
  r.start_time_millis = reports::parse_iso_utc(id.started_utc).value_or(0);
  r.end_time_millis = reports::parse_iso_utc(summary->finished_utc).value_or(r.start_time_millis);
  r.outcome = to_report_outcome(summary->outcome);
  if (!summary->message.empty())
    r.outcome_details.push_back({reports::to_string(r.outcome), summary->message});
  r.metadata = {{"run_id", std::to_string(run)},
                {"procedure", id.procedure_name},
                {"procedure_version", id.procedure_version},
                {"operator", id.operator_name},
                {"software_version", id.software_version},
                {"procedure_path", id.procedure_path},
                {"procedure_sha256", id.procedure_sha256},
                {"rig_path", id.rig_path},
                {"rig_sha256", id.rig_sha256},
                {"sensor_path", id.sensor_path},
                {"sensor_sha256", id.sensor_sha256},
                {"calibration_date", id.calibration_date},
                {"command_line", id.command_line},
                {"started_utc", id.started_utc},
                {"finished_utc", summary->finished_utc}};
  for (const auto& [name, path, sha] :
       {std::tuple{"procedure", id.procedure_path, id.procedure_sha256},
        std::tuple{"rig", id.rig_path, id.rig_sha256},
        std::tuple{"sensor", id.sensor_path, id.sensor_sha256}}) {
    if (path.empty()) continue;
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    r.attachments.push_back(
        {name, path, "application/yaml", sha, ec ? -1 : static_cast<std::int64_t>(size)});
  }

  std::map<std::string, std::string> groups;
  std::optional<RigDescription> rig;
  std::vector<solver::Vec3> leds;
  if (options.with_files) {
    groups = step_groups(id.procedure_path);
    if (!id.rig_path.empty() && fs::exists(id.rig_path)) {
      try {
        rig = load_rig_file(id.rig_path);
        for (const auto& l : rig->leds.leds) {
          leds.push_back(l.position_world_mm);
          r.leds_world_mm.push_back(
              {l.position_world_mm.x(), l.position_world_mm.y(), l.position_world_mm.z()});
        }
        r.sensor_units = unit_infos(rig->sensor);
        // The sensor the run used must be the one the rig names now.
        if (!id.sensor_sha256.empty() && file_sha(rig->sensor_file) != id.sensor_sha256)
          r.log_records.push_back(
              {"WARNING", "report",
               "sensor file changed since the run; residuals use the current one",
               r.end_time_millis});
      } catch (const std::exception& e) {
        rig.reset();
        r.log_records.push_back({"WARNING", "report",
                                 std::string("rig file not loaded: ") + e.what(),
                                 r.end_time_millis});
      }
    }
  }

  for (const auto& s : *steps) {
    reports::Phase p;
    p.name = s.step;
    p.kind = s.kind;
    p.group = groups.contains(s.step) ? groups[s.step] : "";
    p.attempt = s.attempt;
    p.outcome = to_report_outcome(s.outcome);
    p.message = s.message;
    p.start_ns = s.started_ns;
    p.end_ns = s.finished_ns;
    for (const auto& m : *measurements) {
      if (m.step != s.step || m.attempt != s.attempt) continue;
      reports::Measurement out;
      out.name = m.name;
      out.measured_value = m.value;
      out.units = reports::unit_for(m.unit);
      out.limits = {m.min, m.max, m.equals, m.tolerance, m.marginal_band};
      out.statistic = m.statistic;
      out.outcome = to_report_outcome(m.outcome);
      out.marginal = m.marginal;
      out.retry_count = m.attempt - 1;
      p.measurements.push_back(out);
    }
    auto poses = j.poses(run, s.step, s.attempt);
    if (!poses) return fail(poses.error());
    for (const auto& ps : *poses) {
      reports::PoseSample q;
      q.index = ps.index;
      q.repeat = ps.repeat;
      q.commanded = ps.commanded;
      q.actual = ps.actual;
      q.truth = ps.truth;
      q.solved = ps.solved;
      q.status = ps.status;
      q.t_ns = ps.t_ns;
      for (const auto& o : ps.observations)
        q.observations.push_back({o.led, o.unit, o.u_px, kNaN, o.status});
      if (rig) add_residuals(q, rig->sensor, leds);
      p.poses.push_back(std::move(q));
    }
    r.log_records.push_back({p.outcome == reports::Outcome::kPass ? "INFO" : "WARNING", "sequencer",
                             s.step + " (" + s.kind + ", attempt " + std::to_string(s.attempt) +
                                 "): " + reports::to_string(p.outcome) +
                                 (s.message.empty() ? "" : " -- " + s.message),
                             r.start_time_millis + s.finished_ns / 1000000});
    r.phases.push_back(std::move(p));
  }
  return r;
}

}  // namespace ypsrig::rig
