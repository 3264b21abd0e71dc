#include "ypsrig/rig/report_loader.hpp"
#include "ypsrig/foundation/digest.hpp"
#include "ypsrig/foundation/utc.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>

#include <fmt/format.h>
#include <openssl/evp.h>

#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/journal/run_models.hpp"
#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::rig {

namespace {

namespace fs = std::filesystem;
using reports::kNaN;

// ---- the procedure file: step groups (version-1 journals), steps never run

struct ProcedureStep {
  std::string name, kind, group;
};

void collect_steps(const std::vector<procedure::Step>& steps, const std::string& group,
                   std::vector<ProcedureStep>& out) {
  for (const auto& s : steps) {
    out.push_back({s.name, s.kind(), group});
    if (const auto* g = std::get_if<procedure::GroupStep>(&s.body))
      collect_steps(g->steps, group + "." + s.name, out);
  }
}

// Every step of the procedure file in order, with its section/group; empty
// when the file is missing, does not parse, or is no longer the file the run
// used (sha256 differs).
std::vector<ProcedureStep> procedure_steps(const std::string& path, const std::string& sha256) {
  std::vector<ProcedureStep> out;
  if (path.empty() || !fs::exists(path)) return out;
  try {
    const auto h = ypsrig::sha256_file(path);
    if (!sha256.empty() && (!h || *h != sha256)) return out;
    const auto parsed = procedure::parse_procedure_file(path);
    if (!parsed.errors.empty()) return out;
    collect_steps(parsed.procedure.setup, "setup", out);
    collect_steps(parsed.procedure.main, "main", out);
    collect_steps(parsed.procedure.teardown, "teardown", out);
  } catch (const std::exception&) {
    out.clear();  // best effort: the report still renders without them
  }
  return out;
}

// The SHA-1 OpenHTF wants (an attachment's identity there, not security), of the file as it is now,
// when it is still the file that was recorded (same SHA-256); "" otherwise.
std::string sha1_if_unchanged(const std::string& path, const std::string& sha256) {
  if (path.empty()) return "";
  std::ifstream in(path, std::ios::binary);
  if (!in) return "";
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!sha256.empty() && ypsrig::sha256_hex(bytes) != sha256) return "";
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned n = 0;
  EVP_Digest(bytes.data(), bytes.size(), md, &n, EVP_sha1(), nullptr);
  std::string hex;
  for (unsigned i = 0; i < n; ++i) hex += fmt::format("{:02x}", md[i]);
  return hex;
}

// The sequencer's message for a step that overran its timeout.
bool timed_out(const journal::StepRecord& s) {
  return s.outcome == journal::Outcome::kError &&
         (s.message.starts_with("timeout:") ||
          s.message.find("ran past its timeout") != std::string::npos);
}

// ---- sensor models ----------------------------------------------------------

std::vector<reports::UnitModelInfo> unit_infos(const CalibrationFile& f, bool fitted) {
  std::vector<reports::UnitModelInfo> v;
  for (std::size_t i = 0; i < f.units.size(); ++i) {
    const auto& u = f.units[i];
    reports::UnitModelInfo info;
    info.name = "unit " + std::to_string(i + 1);
    info.model = solver::to_string(u.model.kind());
    for (const auto& p : u.parameters) info.parameters[p.name] = p.value;
    info.rms_px = fitted ? u.rms_px : kNaN;
    info.points_used = u.points_used;
    v.push_back(std::move(info));
  }
  return v;
}

struct ModelInUse {
  std::int64_t after_pose = 0;
  solver::Sensor sensor;
};

// observed - predicted u (px) of every observation, at the solved pose.
void add_residuals(reports::PoseSample& p, const solver::Sensor& sensor,
                   const std::vector<solver::Vec3>& leds) {
  if (!std::isfinite(p.solved[0]) || !std::isfinite(p.solved[3])) return;
  const solver::Rigid T_body_world = journal::rigid(p.solved).inverse();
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
  const auto h = ypsrig::sha256_file(path);
  return h ? *h : "";
}

std::string logger_of(const std::string& step) {
  return step.empty() ? "ypsrig.run" : "ypsrig.phase." + step;
}

}  // namespace

Result<reports::Record> load_record(journal::Journal& j, journal::RunId run,
                                    const RecordLoadOptions& options) {
  auto summary = j.run(run);
  if (!summary) return fail(summary.error());
  auto steps = j.steps(run);
  if (!steps) return fail(steps.error());
  auto measurements = j.measurements(run);
  if (!measurements) return fail(measurements.error());
  auto models = j.sensor_models(run);
  if (!models) return fail(models.error());
  auto placements = j.placements(run);
  if (!placements) return fail(placements.error());
  auto led_rows = j.leds(run);
  if (!led_rows) return fail(led_rows.error());
  auto attachments = j.attachments(run);
  if (!attachments) return fail(attachments.error());
  auto logs = j.logs(run);
  if (!logs) return fail(logs.error());

  const auto& id = summary->identity;
  reports::Record r;
  r.dut_id = id.serial;
  r.station_id = id.station;
  r.start_time_millis = ypsrig::parse_iso_utc(id.started_utc).value_or(0);
  r.end_time_millis = ypsrig::parse_iso_utc(summary->finished_utc).value_or(r.start_time_millis);
  r.outcome = summary->outcome;
  if (!summary->message.empty())
    r.outcome_details.push_back({reports::to_string(r.outcome), summary->message});
  r.metadata = {{"run_id", std::to_string(run)},
                {"test_name", id.procedure_name},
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
                {"qualification_path", id.qualification_path},
                {"qualification_sha256", id.qualification_sha256},
                {"qualification_date", id.qualification_utc},
                {"qualification_valid_until", id.qualification_valid_until},
                {"qualification_status", id.qualification_status},
                {"command_line", id.command_line},
                {"started_utc", id.started_utc},
                {"finished_utc", summary->finished_utc}};
  // A run journaled before qualifications existed has none of these.
  for (auto it = r.metadata.begin(); it != r.metadata.end();)
    it = it->first.rfind("qualification_", 0) == 0 && it->second.empty() ? r.metadata.erase(it)
                                                                          : std::next(it);
  for (const auto& l : *logs)
    r.log_records.push_back({l.level, logger_of(l.step), l.message,
                             ypsrig::parse_iso_utc(l.utc).value_or(r.start_time_millis)});
  for (const auto& a : *attachments)
    r.attachments.push_back(
        {a.name, a.path, a.mimetype, a.sha256, a.size, sha1_if_unchanged(a.path, a.sha256), "", 0});

  // The sensor models, each from the pose after `after_pose` on.
  std::vector<ModelInUse> in_use;
  for (const auto& m : *models) {
    CalibrationFile f;
    try {
      f = journal::parse_sensor_text(m.sensor_text);
    } catch (const std::exception& e) {
      return fail(
          Error{ErrorCode::kIo,
                "the journal's sensor model (" + m.source + ") does not read back: " + e.what(),
                false, "journal", j.path()});
    }
    r.sensor_models.push_back({m.source, m.step, m.attempt, m.path, m.sha256, m.created_utc,
                               m.model, m.points, m.design_verdict, m.design_message,
                               m.joint_mount_base, unit_infos(f, m.source != "rig")});
    // The calibration file a calibrate step wrote belongs to that step.
    if (m.source == "calibrate" && !m.path.empty()) {
      std::error_code ec;
      const auto size = fs::file_size(m.path, ec);
      r.attachments.push_back({fs::path(m.path).filename().string(), m.path, "application/yaml",
                               m.sha256, ec ? -1 : static_cast<std::int64_t>(size),
                               sha1_if_unchanged(m.path, m.sha256), m.step, m.attempt});
    }
    in_use.push_back({m.after_pose, f.sensor});
  }
  for (const auto& p : *placements)
    r.placements.push_back({p.source, p.step, p.attempt, p.mount, p.base, p.rms_mm});
  if (!r.sensor_models.empty()) {
    const auto& first = r.sensor_models.front();
    r.metadata["calibration_source"] = first.source;
    r.metadata["calibration_path"] = first.path;
    r.metadata["calibration_sha256"] = first.sha256;
    r.metadata["calibration_model"] = first.model;
    r.sensor_units = r.sensor_models.back().units;
  }
  std::vector<solver::Vec3> leds;
  for (const auto& l : *led_rows) {
    if (static_cast<std::size_t>(l.led) != leds.size()) break;  // the bank is indexed densely
    leds.push_back({l.position_world_mm[0], l.position_world_mm[1], l.position_world_mm[2]});
    r.leds_world_mm.push_back(l.position_world_mm);
  }

  // A version-1 journal: groups, LEDs and the nominal sensor from the files.
  std::map<std::string, std::string> groups;
  const auto listed = options.with_files ? procedure_steps(id.procedure_path, id.procedure_sha256)
                                         : std::vector<ProcedureStep>{};
  const bool v1 = models->empty();
  if (v1 && options.with_files) {
    for (const auto& st : listed) groups[st.name] = st.group;
    for (const auto& [name, path, sha] :
         {std::tuple{"procedure", id.procedure_path, id.procedure_sha256},
          std::tuple{"rig", id.rig_path, id.rig_sha256},
          std::tuple{"sensor", id.sensor_path, id.sensor_sha256}}) {
      if (path.empty() || !attachments->empty()) continue;
      std::error_code ec;
      const auto size = fs::file_size(path, ec);
      r.attachments.push_back({name, path, "application/yaml", sha,
                               ec ? -1 : static_cast<std::int64_t>(size),
                               sha1_if_unchanged(path, sha), "", 0});
    }
    if (!id.rig_path.empty() && fs::exists(id.rig_path)) {
      try {
        const auto rig = load_rig_file(id.rig_path);
        if (leds.empty())
          for (const auto& l : rig.leds.leds) {
            leds.push_back(l.position_world_mm);
            r.leds_world_mm.push_back(
                {l.position_world_mm.x(), l.position_world_mm.y(), l.position_world_mm.z()});
          }
        const auto f = journal::uncalibrated_file(rig.sensor);
        r.sensor_units = unit_infos(f, false);
        in_use.push_back({0, rig.sensor});
        r.log_records.push_back(
            {reports::LogLevel::kWarning, "ypsrig.report",
             "journal version 1: groups, LEDs and the sensor model are read from the procedure "
             "and rig files now (the nominal sensor" +
                 std::string(!id.sensor_sha256.empty() &&
                                     file_sha(rig.sensor_file) != id.sensor_sha256
                                 ? ", which changed since the run"
                                 : "") +
                 "), not from the run",
             r.end_time_millis});
      } catch (const std::exception& e) {
        r.log_records.push_back({reports::LogLevel::kWarning, "ypsrig.report",
                                 std::string("rig file not loaded: ") + e.what(),
                                 r.end_time_millis});
      }
    }
  }

  // Wall time of a step: estimated from the station clock's offset since the
  // first step (the journal records station time only).
  const std::int64_t station0 = steps->empty() ? 0 : steps->front().started_ns;
  const auto wall = [&](std::int64_t ns) {
    return r.start_time_millis + (ns - station0) / 1000000;
  };
  std::set<std::string> ran;
  for (const auto& s : *steps) {
    ran.insert(s.step);
    reports::Phase p;
    p.name = s.step;
    p.kind = s.kind;
    p.group = !s.group.empty() ? s.group : groups.contains(s.step) ? groups[s.step] : "";
    p.attempt = s.attempt;
    p.outcome = timed_out(s) ? reports::Outcome::kTimeout : s.outcome;
    if (p.outcome == reports::Outcome::kTimeout && r.outcome == reports::Outcome::kError)
      r.outcome = reports::Outcome::kTimeout;  // OpenHTF: the test timed out
    p.message = s.message;
    p.start_ns = s.started_ns;
    p.end_ns = s.finished_ns;
    // The step's own wall-clock times (journal 4); journals before them:
    // the run's start plus the station-clock offset, marked estimated.
    const auto started = ypsrig::parse_iso_utc(s.started_utc);
    const auto finished = ypsrig::parse_iso_utc(s.finished_utc);
    if (started && finished) {
      p.start_time_millis = *started;
      p.end_time_millis = *finished;
    } else {
      p.start_time_millis = wall(s.started_ns);
      p.end_time_millis = wall(std::max(s.finished_ns, s.started_ns));
      p.wall_time_estimated = true;
    }
    for (const auto& m : *measurements) {
      if (m.step != s.step || m.attempt != s.attempt) continue;
      reports::Measurement out;
      out.name = m.name;
      out.measured_value = m.value;
      out.units = reports::unit_for(m.unit);
      out.limits = m.limits;
      out.statistic = m.statistic;
      out.outcome = m.outcome;
      out.marginal = m.marginal;
      out.retry_count = m.attempt - 1;
      out.uncertainty = m.uncertainty;
      out.decision = m.decision;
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
      q.position_uncertainty_mm = ps.position_uncertainty_mm;
      q.rotation_uncertainty_rad = ps.attitude_uncertainty_rad;
      q.observations = ps.observations;
      // The model in use at this pose: the last one recorded before it.
      const ModelInUse* model = nullptr;
      for (const auto& m : in_use)
        if (m.after_pose < ps.row_id) model = &m;
      if (model) add_residuals(q, model->sensor, leds);
      p.poses.push_back(std::move(q));
    }
    r.phases.push_back(std::move(p));
  }
  // A track step's per-flash file belongs to its phase; its samples are read
  // when the file is still the one recorded (sha1_if_unchanged gave a hash).
  for (auto& a : r.attachments) {
    if (!a.name.ends_with(".track.csv")) continue;
    for (auto& p : r.phases) {
      if (a.name != p.name + "-" + std::to_string(p.attempt) + ".track.csv") continue;
      a.step = p.name;
      a.attempt = p.attempt;
      if (a.sha1.empty()) break;
      try {
        const auto t = CsvTable::read_file(
            a.path, {"t_s", "x", "y", "true_x", "true_y", "position_error_mm",
                     "attitude_error_deg", "latency_ms"});
        for (std::size_t i = 0; i < t.rows(); ++i)
          p.track.push_back({t.number(i, "t_s"), t.number(i, "x", true), t.number(i, "y", true),
                             t.number(i, "true_x", true), t.number(i, "true_y", true),
                             t.number(i, "position_error_mm", true),
                             t.number(i, "attitude_error_deg", true),
                             t.number(i, "latency_ms", true)});
      } catch (const ConfigError& e) {
        r.log_records.push_back({reports::LogLevel::kWarning, "ypsrig.report",
                                 "the track file does not read back: " + std::string(e.what()),
                                 r.end_time_millis});
        p.track.clear();
      }
      break;
    }
  }
  // Steps of the procedure the finished run never reached: skipped.
  if (r.outcome != reports::Outcome::kRunning)
    for (const auto& st : listed) {
      if (ran.contains(st.name)) continue;
      reports::Phase p;
      p.name = st.name;
      p.kind = st.kind;
      p.group = st.group;
      p.attempt = 0;
      p.outcome = reports::Outcome::kSkip;
      p.message = "not run: the run ended before this step";
      p.start_time_millis = p.end_time_millis = r.end_time_millis;
      r.phases.push_back(std::move(p));
    }
  return r;
}

}  // namespace ypsrig::rig
