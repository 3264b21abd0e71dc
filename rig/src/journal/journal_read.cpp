#include "sqlite_db.hpp"

#include <fmt/format.h>
#include <string>
#include <vector>

namespace ypsrig::rig::journal {

namespace {
Result<std::optional<RunId>> one_run(Stmt& s, RunId run) {
  s.bind(run);
  const int rc = s.step();
  if (rc == SQLITE_DONE) return std::optional<RunId>{};
  if (rc != SQLITE_ROW) return fail(s.error());
  const RunId other = s.i64(0);
  s.reset();
  return std::optional<RunId>{other};
}
}  // namespace

Result<std::optional<RunId>> Journal::resumed_from(RunId run) {
  return one_run(impl_->stmt("SELECT resumed_from FROM resumes WHERE run_id=?"), run);
}

Result<std::optional<RunId>> Journal::resumed_by(RunId run) {
  return one_run(impl_->stmt("SELECT run_id FROM resumes WHERE resumed_from=?"), run);
}

namespace {
constexpr const char* kRunColumns =
    "SELECT id, procedure_name, procedure_version, serial, station, operator, software_version, "
    "procedure_path, procedure_sha256, rig_path, rig_sha256, sensor_path, sensor_sha256, "
    "calibration_date, command_line, started_utc, finished_utc, outcome, message, uuid, "
    "qualification_path, qualification_sha256, qualification_utc, qualification_valid_until, "
    "qualification_status FROM runs";

RunSummary read_run(const Stmt& s) {
  RunSummary r;
  r.id = s.i64(0);
  auto& i = r.identity;
  i.procedure_name = s.text(1);
  i.procedure_version = s.text(2);
  i.serial = s.text(3);
  i.station = s.text(4);
  i.operator_name = s.text(5);
  i.software_version = s.text(6);
  i.procedure_path = s.text(7);
  i.procedure_sha256 = s.text(8);
  i.rig_path = s.text(9);
  i.rig_sha256 = s.text(10);
  i.sensor_path = s.text(11);
  i.sensor_sha256 = s.text(12);
  i.calibration_date = s.text(13);
  i.command_line = s.text(14);
  i.started_utc = s.text(15);
  r.finished_utc = s.text(16);
  r.outcome = reports::parse_outcome(s.text(17)).value_or(Outcome::kError);
  r.message = s.text(18);
  r.uuid = s.text(19);
  i.qualification_path = s.text(20);
  i.qualification_sha256 = s.text(21);
  i.qualification_utc = s.text(22);
  i.qualification_valid_until = s.text(23);
  i.qualification_status = s.text(24);
  return r;
}
}  // namespace

Result<RunSummary> Journal::run(RunId run) {
  static const std::string sql = std::string(kRunColumns) + " WHERE id=?";
  auto& s = impl_->stmt(sql.c_str());
  s.bind(run);
  const int rc = s.step();
  if (rc == SQLITE_DONE)
    return fail(ErrorCode::kInvalidArgument, fmt::format("run {} is not in the journal", run));
  if (rc != SQLITE_ROW) return fail(s.error());
  return read_run(s);
}

Result<std::vector<RunSummary>> Journal::runs() {
  static const std::string sql = std::string(kRunColumns) + " ORDER BY id";
  auto& s = impl_->stmt(sql.c_str());
  std::vector<RunSummary> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW) out.push_back(read_run(s));
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<std::vector<StepRecord>> Journal::steps(RunId run) {
  auto& s = impl_->stmt(
      "SELECT step, kind, attempt, outcome, message, started_ns, finished_ns, section, grp, "
      "started_utc, finished_utc FROM steps WHERE run_id=? ORDER BY started_ns, rowid");
  s.bind(run);
  std::vector<StepRecord> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW) {
    StepRecord r;
    r.step = s.text(0);
    r.kind = s.text(1);
    r.attempt = static_cast<int>(s.i64(2));
    r.outcome = reports::parse_outcome(s.text(3)).value_or(Outcome::kError);
    r.message = s.text(4);
    r.started_ns = s.i64(5);
    r.finished_ns = s.i64(6);
    r.section = s.text(7);
    r.group = s.text(8);
    r.started_utc = s.text(9);
    r.finished_utc = s.text(10);
    out.push_back(r);
  }
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<std::vector<MeasurementRecord>> Journal::measurements(RunId run) {
  auto& s = impl_->stmt(
      "SELECT step, attempt, name, value, unit, lim_min, lim_max, lim_equals, tolerance, "
      "marginal_band, statistic, outcome, marginal, u_standard, u_expanded, u_k, rule, "
      "guard_band, acc_min, acc_max, pfa, decision, id FROM measurements WHERE run_id=? ORDER BY "
      "id");
  s.bind(run);
  std::vector<MeasurementRecord> out;
  std::vector<std::int64_t> ids;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW) {
    MeasurementRecord m;
    m.step = s.text(0);
    m.attempt = static_cast<int>(s.i64(1));
    m.name = s.text(2);
    m.value = s.real(3);
    m.unit = s.text(4);
    m.limits = {s.opt(5), s.opt(6), s.opt(7), s.real(8), s.real(9)};
    m.statistic = s.text(10);
    m.outcome = reports::parse_outcome(s.text(11)).value_or(Outcome::kError);
    m.marginal = s.i64(12) != 0;
    if (const auto u = s.opt(13)) m.uncertainty = Uncertainty{*u, s.real(14), s.real(15), {}};
    m.decision = {s.text(16), s.real(17), s.opt(18), s.opt(19), s.real(20), s.text(21)};
    ids.push_back(s.i64(22));
    out.push_back(m);
  }
  if (rc != SQLITE_DONE) return fail(s.error());
  for (std::size_t k = 0; k < out.size(); ++k) {
    if (!out[k].uncertainty) continue;
    auto& b = impl_->stmt(
        "SELECT source, standard FROM measurement_budget WHERE measurement_id=? ORDER BY line");
    b.bind(ids[k]);
    while ((rc = b.step()) == SQLITE_ROW)
      out[k].uncertainty->budget.push_back({b.text(0), b.real(1)});
    if (rc != SQLITE_DONE) return fail(b.error());
  }
  return out;
}

Result<std::vector<PoseRecord>> Journal::poses(RunId run, const std::string& step, int attempt,
                                               bool with_raw) {
  std::vector<PoseRecord> out;
  std::vector<std::int64_t> ids;
  {
    auto& s = impl_->stmt(
        "SELECT id, idx, rep, cmd_x, cmd_y, cmd_z, cmd_yaw, cmd_pitch, cmd_roll, act_x, act_y, "
        "act_z, act_yaw, act_pitch, act_roll, true_x, true_y, true_z, true_qw, true_qx, true_qy, "
        "true_qz, sol_x, sol_y, sol_z, sol_qw, sol_qx, sol_qy, sol_qz, status, t_ns, pos_u_mm, "
        "att_u_rad FROM poses WHERE run_id=? AND step=? AND attempt=? ORDER BY idx");
    s.bind(run).bind(step).bind(attempt);
    int rc;
    while ((rc = s.step()) == SQLITE_ROW) {
      PoseRecord p;
      p.step = step;
      p.attempt = attempt;
      ids.push_back(s.i64(0));
      p.index = s.i64(1);
      p.repeat = static_cast<int>(s.i64(2));
      int c = 3;
      for (double& v : p.commanded.values) v = s.real(c++);
      for (double& v : p.actual.values) v = s.real(c++);
      for (double& v : p.truth) v = s.real(c++);
      for (double& v : p.solved) v = s.real(c++);
      p.status = s.text(c++);
      p.t_ns = s.i64(c++);
      p.position_uncertainty_mm = s.real(c++);
      p.attitude_uncertainty_rad = s.real(c);
      p.row_id = ids.back();
      out.push_back(std::move(p));
    }
    if (rc != SQLITE_DONE) return fail(s.error());
  }
  for (std::size_t k = 0; k < out.size(); ++k) {
    auto& s = impl_->stmt(
        "SELECT led, unit, u_px, status FROM observations WHERE pose_id=? ORDER BY led, unit");
    s.bind(ids[k]);
    int rc;
    while ((rc = s.step()) == SQLITE_ROW)
      out[k].observations.push_back(
          {static_cast<int>(s.i64(0)), static_cast<int>(s.i64(1)), s.real(2), s.text(3)});
    if (rc != SQLITE_DONE) return fail(s.error());
    auto& st = impl_->stmt("SELECT state FROM pose_rig_state WHERE pose_id=?");
    st.bind(ids[k]);
    if ((rc = st.step()) == SQLITE_ROW) out[k].rig_state = st.blob_bytes(0);
    if (rc != SQLITE_ROW && rc != SQLITE_DONE) return fail(st.error());
    st.reset();
    if (!with_raw) continue;
    auto& r =
        impl_->stmt("SELECT led, unit, counts FROM raw_lines WHERE pose_id=? ORDER BY led, unit");
    r.bind(ids[k]);
    while ((rc = r.step()) == SQLITE_ROW)
      out[k].raw_lines.push_back(
          {static_cast<int>(r.i64(0)), static_cast<int>(r.i64(1)), r.blob_u16(2)});
    if (rc != SQLITE_DONE) return fail(r.error());
  }
  return out;
}

Result<std::int64_t> Journal::pose_count(RunId run) {
  auto& s = impl_->stmt("SELECT count(*) FROM poses WHERE run_id=?");
  s.bind(run);
  if (s.step() != SQLITE_ROW) return fail(s.error());
  return s.i64(0);
}

Result<std::int64_t> Journal::observation_count(RunId run) {
  auto& s = impl_->stmt(
      "SELECT count(*) FROM observations o JOIN poses p ON o.pose_id = p.id WHERE p.run_id=?");
  s.bind(run);
  if (s.step() != SQLITE_ROW) return fail(s.error());
  return s.i64(0);
}

Result<std::optional<ResumePoint>> Journal::resume_point(RunId run) {
  auto& s =
      impl_->stmt("SELECT step, attempt, idx FROM poses WHERE run_id=? ORDER BY id DESC LIMIT 1");
  s.bind(run);
  const int rc = s.step();
  if (rc == SQLITE_DONE) return std::optional<ResumePoint>{};
  if (rc != SQLITE_ROW) return fail(s.error());
  return std::optional<ResumePoint>{ResumePoint{s.text(0), static_cast<int>(s.i64(1)), s.i64(2)}};
}

Result<std::vector<SensorModelRecord>> Journal::sensor_models(RunId run) {
  auto& s = impl_->stmt(
      "SELECT source, step, attempt, after_pose, path, sha256, created_utc, model, points, "
      "design_verdict, design_message, joint_mount_base, sensor_text FROM sensor_models WHERE "
      "run_id=? ORDER BY id");
  s.bind(run);
  std::vector<SensorModelRecord> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW) {
    SensorModelRecord m;
    m.source = s.text(0);
    m.step = s.text(1);
    m.attempt = static_cast<int>(s.i64(2));
    m.after_pose = s.i64(3);
    m.path = s.text(4);
    m.sha256 = s.text(5);
    m.created_utc = s.text(6);
    m.model = s.text(7);
    m.points = static_cast<int>(s.i64(8));
    m.design_verdict = s.text(9);
    m.design_message = s.text(10);
    m.joint_mount_base = s.i64(11) != 0;
    m.sensor_text = s.text(12);
    out.push_back(std::move(m));
  }
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<std::vector<PlacementRecord>> Journal::placements(RunId run) {
  auto& s = impl_->stmt(
      "SELECT source, step, attempt, after_pose, mount_x, mount_y, mount_z, mount_qw, mount_qx, "
      "mount_qy, mount_qz, base_x, base_y, base_z, base_qw, base_qx, base_qy, base_qz, rms_mm "
      "FROM placements WHERE run_id=? ORDER BY id");
  s.bind(run);
  std::vector<PlacementRecord> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW) {
    PlacementRecord p;
    p.source = s.text(0);
    p.step = s.text(1);
    p.attempt = static_cast<int>(s.i64(2));
    p.after_pose = s.i64(3);
    int c = 4;
    for (double& v : p.mount) v = s.real(c++);
    for (double& v : p.base) v = s.real(c++);
    p.rms_mm = s.real(c);
    out.push_back(std::move(p));
  }
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<std::vector<LedRecord>> Journal::leds(RunId run) {
  auto& s = impl_->stmt("SELECT led, name, x, y, z FROM leds WHERE run_id=? ORDER BY led");
  s.bind(run);
  std::vector<LedRecord> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW)
    out.push_back({static_cast<int>(s.i64(0)), s.text(1), {s.real(2), s.real(3), s.real(4)}});
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<std::vector<AttachmentRecord>> Journal::attachments(RunId run) {
  auto& s = impl_->stmt(
      "SELECT name, path, mimetype, sha256, size FROM attachments WHERE run_id=? ORDER BY id");
  s.bind(run);
  std::vector<AttachmentRecord> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW)
    out.push_back({s.text(0), s.text(1), s.text(2), s.text(3), s.i64(4)});
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<std::vector<LogRecord>> Journal::logs(RunId run) {
  auto& s = impl_->stmt(
      "SELECT utc, t_ns, level, step, attempt, message FROM log_records WHERE run_id=? ORDER BY "
      "id");
  s.bind(run);
  std::vector<LogRecord> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW)
    out.push_back({s.text(0), s.i64(1),
                   reports::parse_log_level(s.text(2)).value_or(LogLevel::kNotSet), s.text(3),
                   static_cast<int>(s.i64(4)), s.text(5)});
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

}  // namespace ypsrig::rig::journal
