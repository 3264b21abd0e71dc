#include "sqlite_db.hpp"

#include "ypsrig/foundation/utc.hpp"

#include <fmt/format.h>
#include <string>
#include <vector>

namespace ypsrig::rig::journal {

Result<RunId> Journal::begin_run(const RunIdentity& id) {
  static const std::string sql = fmt::format(
      "INSERT INTO runs (procedure_name, procedure_version, serial, station, operator, "
      "software_version, procedure_path, procedure_sha256, rig_path, rig_sha256, sensor_path, "
      "sensor_sha256, calibration_date, command_line, started_utc, qualification_path, "
      "qualification_sha256, qualification_utc, qualification_valid_until, qualification_status, "
      "uuid) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,{})",
      kUuidSql);
  auto& s = impl_->stmt(sql.c_str());
  s.bind(id.procedure_name).bind(id.procedure_version).bind(id.serial).bind(id.station);
  s.bind(id.operator_name).bind(id.software_version).bind(id.procedure_path);
  s.bind(id.procedure_sha256).bind(id.rig_path).bind(id.rig_sha256).bind(id.sensor_path);
  s.bind(id.sensor_sha256).bind(id.calibration_date).bind(id.command_line);
  s.bind(id.started_utc.empty() ? utc_now() : id.started_utc);
  s.bind(id.qualification_path).bind(id.qualification_sha256).bind(id.qualification_utc);
  s.bind(id.qualification_valid_until).bind(id.qualification_status);
  if (auto r = impl_->done(s); !r) return fail(r.error());
  return static_cast<RunId>(sqlite3_last_insert_rowid(impl_->db));
}

Result<RunId> Journal::begin_resumed_run(const RunIdentity& id, RunId from) {
  auto tx = begin_transaction(*impl_);
  if (!tx) return fail(tx.error());
  auto body = [&]() -> Result<RunId> {
    if (auto old = run(from); !old) return fail(old.error());
    auto run_id = begin_run(id);
    if (!run_id) return run_id;
    auto& s = impl_->stmt("INSERT INTO resumes (run_id, resumed_from) VALUES (?,?)");
    s.bind(*run_id).bind(from);
    if (!s.ok() || s.step() != SQLITE_DONE) {
      if (sqlite3_extended_errcode(impl_->db) == SQLITE_CONSTRAINT_UNIQUE)
        return fail(ErrorCode::kInvalidArgument,
                    fmt::format("run {} was already resumed by another run", from));
      return fail(s.error());
    }
    s.reset();
    return run_id;
  };
  auto r = body();
  if (!r) return r;
  if (auto c = tx->commit(); !c) return fail(c.error());
  return r;
}

Result<void> Journal::finish_run(RunId run, Outcome outcome, const std::string& message) {
  auto& s = impl_->stmt("UPDATE runs SET outcome=?, message=?, finished_utc=? WHERE id=?");
  s.bind(std::string(to_string(outcome))).bind(message).bind(utc_now()).bind(run);
  if (auto r = impl_->done(s); !r) return r;
  if (sqlite3_changes(impl_->db) != 1)
    return fail(ErrorCode::kInvalidArgument, fmt::format("run {} is not in the journal", run));
  return {};
}

Result<void> Journal::begin_step(RunId run, const StepRecord& st) {
  auto& s = impl_->stmt(
      "INSERT INTO steps (run_id, step, attempt, kind, outcome, message, started_ns, section, grp, "
      "started_utc) VALUES (?,?,?,?,?,?,?,?,?,?)");
  s.bind(run).bind(st.step).bind(st.attempt).bind(st.kind);
  s.bind(std::string(to_string(Outcome::kRunning))).bind(st.message).bind(st.started_ns);
  s.bind(st.section).bind(st.group).bind(utc_now());
  return impl_->done(s);
}

Result<void> Journal::finish_step(RunId run, const StepRecord& st) {
  auto& s = impl_->stmt(
      "UPDATE steps SET outcome=?, message=?, finished_ns=?, finished_utc=? WHERE run_id=? AND "
      "step=? AND attempt=?");
  s.bind(std::string(to_string(st.outcome))).bind(st.message).bind(st.finished_ns);
  s.bind(utc_now());
  s.bind(run).bind(st.step).bind(st.attempt);
  if (auto r = impl_->done(s); !r) return r;
  if (sqlite3_changes(impl_->db) != 1)
    return fail(
        ErrorCode::kInvalidArgument,
        fmt::format("step '{}' attempt {} of run {} was never begun", st.step, st.attempt, run));
  return {};
}

Result<void> Journal::add_measurement(RunId run, const MeasurementRecord& m) {
  auto& s = impl_->stmt(
      "INSERT INTO measurements (run_id, step, attempt, name, value, unit, lim_min, lim_max, "
      "lim_equals, tolerance, marginal_band, statistic, outcome, marginal, u_standard, "
      "u_expanded, u_k, rule, guard_band, acc_min, acc_max, pfa, decision) "
      "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  s.bind(run).bind(m.step).bind(m.attempt).bind(m.name).bind(m.value).bind(m.unit);
  const Limits& l = m.limits;
  s.bind(l.min).bind(l.max).bind(l.equals).bind(l.tolerance).bind(l.marginal);
  s.bind(m.statistic).bind(std::string(to_string(m.outcome))).bind(int(m.marginal));
  const auto& u = m.uncertainty;
  s.bind(u ? u->standard : kNaN).bind(u ? u->expanded : kNaN).bind(u ? u->coverage_factor : kNaN);
  const Decision& d = m.decision;
  s.bind(d.rule).bind(d.guard_band).bind(d.acceptance_min).bind(d.acceptance_max).bind(d.pfa);
  s.bind(d.outcome);
  if (auto r = impl_->done(s); !r) return r;
  if (!u) return {};
  const std::int64_t id = sqlite3_last_insert_rowid(impl_->db);
  for (std::size_t k = 0; k < u->budget.size(); ++k) {
    auto& b = impl_->stmt(
        "INSERT INTO measurement_budget (measurement_id, line, source, standard) VALUES "
        "(?,?,?,?)");
    b.bind(id).bind(static_cast<std::int64_t>(k)).bind(u->budget[k].source);
    b.bind(u->budget[k].standard);
    if (auto r = impl_->done(b); !r) return r;
  }
  return {};
}

Result<void> Journal::commit_pose(RunId run, const PoseRecord& p) {
  auto tx = begin_transaction(*impl_);
  if (!tx) return fail(tx.error());
  auto body = [&]() -> Result<void> {
    auto& s = impl_->stmt(
        "INSERT INTO poses (run_id, step, attempt, idx, rep, cmd_x, cmd_y, cmd_z, cmd_yaw, "
        "cmd_pitch, cmd_roll, act_x, act_y, act_z, act_yaw, act_pitch, act_roll, true_x, true_y, "
        "true_z, true_qw, true_qx, true_qy, true_qz, sol_x, sol_y, sol_z, sol_qw, sol_qx, sol_qy, "
        "sol_qz, status, t_ns, pos_u_mm, att_u_rad) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,"
        "?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
    s.bind(run).bind(p.step).bind(p.attempt).bind(p.index).bind(p.repeat);
    for (double v : p.commanded.values) s.bind(v);
    for (double v : p.actual.values) s.bind(v);
    for (double v : p.truth) s.bind(v);
    for (double v : p.solved) s.bind(v);
    s.bind(p.status).bind(p.t_ns).bind(p.position_uncertainty_mm).bind(p.attitude_uncertainty_rad);
    if (!s.ok() || s.step() != SQLITE_DONE) {
      if (sqlite3_extended_errcode(impl_->db) == SQLITE_CONSTRAINT_UNIQUE)
        return fail(ErrorCode::kInvalidArgument,
                    fmt::format("pose {} of step '{}' attempt {} of run {} is already committed",
                                p.index, p.step, p.attempt, run));
      return fail(s.error());
    }
    const std::int64_t pose_id = sqlite3_last_insert_rowid(impl_->db);
    for (const auto& o : p.observations) {
      auto& so = impl_->stmt(
          "INSERT INTO observations (pose_id, led, unit, u_px, status) VALUES (?,?,?,?,?)");
      so.bind(pose_id).bind(o.led).bind(o.unit).bind(o.u_px).bind(o.status);
      if (auto r = impl_->done(so); !r) return r;
    }
    for (const auto& l : p.raw_lines) {
      std::vector<unsigned char> bytes(l.counts.size() * 2);
      for (std::size_t k = 0; k < l.counts.size(); ++k) {
        bytes[2 * k] = static_cast<unsigned char>(l.counts[k] & 0xff);
        bytes[2 * k + 1] = static_cast<unsigned char>(l.counts[k] >> 8);
      }
      auto& sr = impl_->stmt("INSERT INTO raw_lines (pose_id, led, unit, counts) VALUES (?,?,?,?)");
      sr.bind(pose_id).bind(l.led).bind(l.unit).bind_blob(bytes.data(), bytes.size());
      if (auto r = impl_->done(sr); !r) return r;
    }
    if (!p.rig_state.empty()) {
      auto& st = impl_->stmt("INSERT INTO pose_rig_state (pose_id, state) VALUES (?,?)");
      st.bind(pose_id).bind_blob(p.rig_state.data(), p.rig_state.size());
      if (auto r = impl_->done(st); !r) return r;
    }
    return {};
  };
  if (auto r = body(); !r) return r;
  return tx->commit();
}

Result<std::int64_t> Journal::last_pose_row(RunId run) {
  auto& s = impl_->stmt("SELECT coalesce(max(id), 0) FROM poses WHERE run_id=?");
  s.bind(run);
  if (s.step() != SQLITE_ROW) return fail(s.error());
  return s.i64(0);
}

Result<void> Journal::add_sensor_model(RunId run, const SensorModelRecord& m) {
  auto after = last_pose_row(run);
  if (!after) return fail(after.error());
  auto& s = impl_->stmt(
      "INSERT INTO sensor_models (run_id, source, step, attempt, after_pose, path, sha256, "
      "created_utc, model, points, design_verdict, design_message, joint_mount_base, sensor_text) "
      "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  s.bind(run).bind(m.source).bind(m.step).bind(m.attempt).bind(*after).bind(m.path).bind(m.sha256);
  s.bind(m.created_utc).bind(m.model).bind(m.points).bind(m.design_verdict).bind(m.design_message);
  s.bind(int(m.joint_mount_base)).bind(m.sensor_text);
  return impl_->done(s);
}

Result<void> Journal::add_placement(RunId run, const PlacementRecord& p) {
  auto after = last_pose_row(run);
  if (!after) return fail(after.error());
  auto& s = impl_->stmt(
      "INSERT INTO placements (run_id, source, step, attempt, after_pose, mount_x, mount_y, "
      "mount_z, mount_qw, mount_qx, mount_qy, mount_qz, base_x, base_y, base_z, base_qw, base_qx, "
      "base_qy, base_qz, rms_mm) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  s.bind(run).bind(p.source).bind(p.step).bind(p.attempt).bind(*after);
  for (double v : p.mount) s.bind(v);
  for (double v : p.base) s.bind(v);
  s.bind(p.rms_mm);
  return impl_->done(s);
}

Result<void> Journal::set_leds(RunId run, const std::vector<LedRecord>& leds) {
  auto tx = begin_transaction(*impl_);
  if (!tx) return fail(tx.error());
  auto body = [&]() -> Result<void> {
    for (const auto& l : leds) {
      auto& s = impl_->stmt(
          "INSERT OR REPLACE INTO leds (run_id, led, name, x, y, z) VALUES (?,?,?,?,?,?)");
      s.bind(run).bind(l.led).bind(l.name);
      for (double v : l.position_world_mm) s.bind(v);
      if (auto r = impl_->done(s); !r) return r;
    }
    return {};
  };
  if (auto r = body(); !r) return r;
  return tx->commit();
}

Result<void> Journal::add_attachment(RunId run, const AttachmentRecord& a) {
  auto& s = impl_->stmt(
      "INSERT INTO attachments (run_id, name, path, mimetype, sha256, size) VALUES (?,?,?,?,?,?)");
  s.bind(run).bind(a.name).bind(a.path).bind(a.mimetype).bind(a.sha256).bind(a.size);
  return impl_->done(s);
}

Result<void> Journal::add_log(RunId run, const LogRecord& l) {
  auto& s = impl_->stmt(
      "INSERT INTO log_records (run_id, utc, t_ns, level, step, attempt, message) VALUES "
      "(?,?,?,?,?,?,?)");
  s.bind(run).bind(l.utc.empty() ? utc_now() : l.utc).bind(l.t_ns);
  s.bind(std::string(to_string(l.level))).bind(l.step);
  s.bind(l.attempt).bind(l.message);
  return impl_->done(s);
}

}  // namespace ypsrig::rig::journal
