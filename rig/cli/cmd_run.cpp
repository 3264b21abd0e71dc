// `ypsrig run PROCEDURE --rig RIG ...` — a run of a procedure on a rig: the
// one place where concrete devices (rig_factory) meet the sequencer.
//
// Order: load and validate the procedure and the rig; check every pose
// against the soft limits and the field of view (all before the stage
// moves); open the journal and record the run's identity; bring the devices
// up; run; record the outcome; write the run record; devices back to safe.
// Exit codes: 0 PASS, 1 FAIL, 2 bad input, 3 ERROR or ABORTED.
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include <fmt/format.h>

#include "cli.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/engine/sequencer.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/procedure/pose_plan.hpp"
#include "ypsrig/rig/rig_factory.hpp"

namespace ypsrig::cli {

namespace {

namespace fs = std::filesystem;
using rig::engine::Outcome;

struct RunArgs {
  std::string procedure, rig, serial, out = "runs", db, station = "unknown", operator_name;
  std::string calibration;  // calibration file: the sensor model instead of the rig's nominal
  std::vector<std::string> answers;
  bool batch = false;
  long long resume = 0;
  std::string journal_sync = "full";  // full: power-loss durable; normal: process crash only
};

std::string sha_or_empty(const std::string& path) {
  if (path.empty()) return "";
  auto h = rig::journal::sha256_file(path);
  return h ? *h : "";
}

nlohmann::json calibration_json(const rig::engine::CalibrationOutcome& c) {
  nlohmann::json j = {{"step", c.step},
                      {"model", solver::to_string(c.calibration.kind)},
                      {"points", c.calibration.points},
                      {"design_verdict", solver::to_string(c.calibration.design.verdict)},
                      {"design_message", c.calibration.design.message},
                      {"joint_mount_base", c.joint},
                      {"iterations", c.iterations},
                      {"file", c.written}};
  for (const auto& u : c.calibration.units)
    j["units"].push_back({{"rms_px", u.rms_px}, {"points_used", u.points_used}});
  auto placement = [](const solver::Rigid& T) {
    return nlohmann::json{{"xyz_mm", {T.t.x(), T.t.y(), T.t.z()}}};
  };
  j["mount"] = placement(c.T_flange_body);
  j["base"] = placement(c.T_world_base);
  return j;
}

nlohmann::json record_json(const rig::journal::RunSummary& run, const rig::engine::RunReport& rep,
                           const rig::engine::HardwareExecutor& exec) {
  nlohmann::json j;
  if (exec.calibration()) j["calibration"] = calibration_json(*exec.calibration());
  const auto& id = run.identity;
  j["run"] = run.id;
  j["outcome"] = to_string(rep.outcome);
  j["marginal"] = rep.marginal();
  j["message"] = rep.message;
  j["identity"] = {{"procedure", id.procedure_name},
                   {"procedure_version", id.procedure_version},
                   {"serial", id.serial},
                   {"station", id.station},
                   {"operator", id.operator_name},
                   {"software_version", id.software_version},
                   {"procedure_sha256", id.procedure_sha256},
                   {"rig_sha256", id.rig_sha256},
                   {"sensor_sha256", id.sensor_sha256},
                   {"calibration_date", id.calibration_date},
                   {"started_utc", id.started_utc}};
  for (const auto& s : rep.steps) {
    nlohmann::json st = {{"step", s.step},
                         {"kind", s.kind},
                         {"section", s.section},
                         {"attempts", s.attempts},
                         {"outcome", to_string(s.outcome)},
                         {"counts", s.counts},
                         {"message", s.message}};
    for (const auto& m : s.measurements) {
      nlohmann::json mj = {{"name", m.spec.name},
                           {"metric", m.spec.metric},
                           {"unit", m.spec.unit},
                           {"statistic", rig::procedure::to_string(m.spec.stat)},
                           {"limits", m.spec.limits.describe()},
                           {"outcome", m.verdict.pass ? "PASS" : "FAIL"},
                           {"marginal", m.verdict.marginal}};
      if (std::isfinite(m.value))
        mj["value"] = m.value;
      else
        mj["value"] = nullptr;
      st["measurements"].push_back(mj);
    }
    j["steps"].push_back(st);
  }
  return j;
}

// Ctrl-C (or SIGTERM) once: terminate (the current step stops, teardown
// runs); twice: abort (straight to the safe state). The signals are taken by
// a thread with sigwait, so no handler and no global state is involved.
class StopSignals {
 public:
  explicit StopSignals(rig::engine::RunControl& control) {
    sigemptyset(&set_);
    for (int s : {SIGINT, SIGTERM, SIGUSR1}) sigaddset(&set_, s);
    pthread_sigmask(SIG_BLOCK, &set_, &old_);
    thread_ = std::thread([this, &control] {
      for (int presses = 0;;) {
        int sig = 0;
        if (sigwait(&set_, &sig) != 0 || sig == SIGUSR1) return;
        if (++presses == 1) {
          std::cerr << "\nypsrig: stopping after the current operation (teardown runs); "
                       "again to abort\n";
          control.request_terminate();
        } else {
          std::cerr << "\nypsrig: aborting\n";
          control.request_abort();
        }
      }
    });
  }
  ~StopSignals() {
    pthread_kill(thread_.native_handle(), SIGUSR1);
    thread_.join();
    pthread_sigmask(SIG_SETMASK, &old_, nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  sigset_t set_{}, old_{};
  std::thread thread_;
};

int exit_for(Outcome o) {
  switch (o) {
    case Outcome::kPass:
      return kExitPass;
    case Outcome::kFail:
      return kExitFail;
    default:
      return kExitAborted;
  }
}

int run_command(const RunArgs& a) {
  // From the start, so that a Ctrl-C at any moment ends in the safe state.
  rig::engine::RunControl control;
  StopSignals stop(control);
  // 1. Everything is validated before any device is touched.
  auto parsed = rig::procedure::parse_procedure_file(a.procedure);
  if (!parsed.errors.empty()) {
    for (const auto& e : parsed.errors) std::cerr << e.what() << "\n";
    return kExitBadInput;
  }
  const auto& proc = parsed.procedure;
  const rig::RigDescription desc = rig::load_rig_file(a.rig);
  rig::RigDevices devices = rig::build_rig(desc);

  rig::engine::RigModel model;
  model.sensor = desc.sensor;
  model.nominal_sensor = desc.sensor;
  std::string calibration_date;
  if (!a.calibration.empty()) {
    const auto cal = rig::load_calibration_file(a.calibration);
    if (cal.sensor.size() != desc.sensor.size())
      throw rig::ConfigError(
          {a.calibration, 0, 0}, "units", std::to_string(cal.sensor.size()),
          "as many units as the rig's sensor (" + std::to_string(desc.sensor.size()) + ")");
    model.sensor = cal.sensor;
    calibration_date = cal.created;
  }
  for (const auto& l : desc.leds.leds) model.leds_world_mm.push_back(l.position_world_mm);
  model.T_flange_body = desc.mount.value_or(solver::Rigid{});
  model.T_world_base = desc.base.value_or(solver::Rigid{});
  fs::create_directories(a.out);
  const std::string db = a.db.empty() ? (fs::path(a.out) / "journal.db").string() : a.db;
  rig::engine::PathOptions path_opt;
  path_opt.output_dir = a.out;
  path_opt.source = db;
  rig::engine::HardwareExecutor exec({*devices.stage, *devices.leds, *devices.ccd, *devices.clock},
                                     model, path_opt);
  const auto problems = rig::procedure::check_against_rig(proc, exec.envelope());
  if (!problems.empty()) {
    for (const auto& e : problems) std::cerr << e.what() << "\n";
    return kExitBadInput;
  }

  // 2. The journal and the run's identity.
  std::map<std::string, std::string> answers;
  if (!a.serial.empty()) answers["serial"] = a.serial;
  if (!a.operator_name.empty()) answers["operator"] = a.operator_name;
  for (const auto& kv : a.answers) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0)
      throw rig::ConfigError({"--answer", 0, 0}, "--answer", kv, "KEY=VALUE");
    answers[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  auto journal = rig::journal::Journal::open(db, a.journal_sync == "normal"
                                                     ? rig::journal::Durability::kProcessCrash
                                                     : rig::journal::Durability::kPowerLoss);
  if (!journal) throw std::runtime_error(journal.error().describe());
  rig::journal::RunIdentity id;
  id.procedure_name = proc.name;
  id.procedure_version = proc.version;
  id.serial = a.serial;
  id.station = a.station;
  id.operator_name = a.operator_name;
  id.software_version = YPSRIG_VERSION;
  id.procedure_path = a.procedure;
  id.procedure_sha256 = sha_or_empty(a.procedure);
  id.rig_path = a.rig;
  id.rig_sha256 = sha_or_empty(a.rig);
  id.sensor_path = desc.sensor_file;
  id.sensor_sha256 = sha_or_empty(desc.sensor_file);
  id.calibration_date = calibration_date;
  id.command_line = "ypsrig run " + a.procedure + " --rig " + a.rig +
                    (a.calibration.empty() ? "" : " --calibration " + a.calibration);
  // Resume: the earlier run's poses are replayed from the journal (the same
  // procedure and rig file, checked by hash); the new run records them again
  // and measures only what follows the resume point.
  std::int64_t replay_count = 0;
  if (a.resume != 0) {
    auto old = journal->run(a.resume);
    if (!old) {
      std::cerr << "ypsrig: --resume " << a.resume << ": " << old.error().describe() << "\n";
      return kExitBadInput;
    }
    if (old->identity.procedure_sha256 != id.procedure_sha256 ||
        old->identity.rig_sha256 != id.rig_sha256) {
      std::cerr << "ypsrig: --resume " << a.resume
                << ": the procedure or the rig file differs from the run's (sha256); resume "
                   "needs the same files\n";
      return kExitBadInput;
    }
    auto steps = journal->steps(a.resume);
    if (!steps) throw std::runtime_error(steps.error().describe());
    rig::engine::HardwareExecutor::ReplayPoses replay;
    for (const auto& st : *steps) {
      auto poses = journal->poses(a.resume, st.step, st.attempt, true);
      if (!poses) throw std::runtime_error(poses.error().describe());
      replay_count += static_cast<std::int64_t>(poses->size());
      if (!poses->empty()) replay[{st.step, st.attempt}] = std::move(*poses);
    }
    exec.set_replay(std::move(replay));
    id.command_line += " --resume " + std::to_string(a.resume);
  }
  auto run_id = journal->begin_run(id);
  if (!run_id) throw std::runtime_error(run_id.error().describe());

  // 3. Devices up, run, record.
  if (auto r = exec.bring_up(); !r) {
    exec.safe_state();
    (void)journal->finish_run(*run_id, Outcome::kError, r.error().describe());
    std::cerr << "ypsrig: cannot bring the rig up: " << r.error().describe() << "\n";
    return kExitAborted;
  }
  rig::engine::SequencerOptions opt;
  opt.answers = answers;
  opt.batch = a.batch;
  opt.in = &std::cin;
  opt.out = &std::cout;
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t done = 0;
  if (!a.batch)
    opt.on_step = [&](const rig::engine::StepReport& s) {
      const double el =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::cout << "[" << ++done << "] " << s.section << " " << s.step << " (" << s.kind
                << ", attempt " << s.attempts << "): " << to_string(s.outcome)
                << (s.marginal() ? " marginal" : "") << "  " << el << " s"
                << (s.message.empty() ? "" : "  -- " + s.message) << "\n";
    };
  // Progress: pose k of n, elapsed and ETA of the step (real time).
  const bool tty = ::isatty(STDOUT_FILENO) != 0;
  std::string progress_step;
  auto step_t0 = t0;
  if (!a.batch)
    opt.on_pose = [&](const std::string& step, std::int64_t k, std::int64_t n) {
      const auto now = std::chrono::steady_clock::now();
      if (step != progress_step) {
        progress_step = step;
        step_t0 = now;
      }
      const double el = std::chrono::duration<double>(now - step_t0).count();
      const double eta = k > 0 ? el / double(k) * double(n - k) : 0.0;
      if (tty || k == n)
        std::cout << (tty ? "\r" : "") << "    " << step << ": pose " << k << " of " << n << ", "
                  << fmt::format("{:.1f} s elapsed, ETA {:.1f} s", el, eta) << (k == n ? "\n" : "")
                  << std::flush;
    };
  if (a.resume != 0)
    std::cout << "resuming run " << a.resume << " as run " << *run_id << ": " << replay_count
              << " poses from the journal\n";
  rig::engine::Sequencer seq(proc, exec, *devices.clock, control, &*journal, *run_id);
  const auto rep = seq.run(opt);
  if (auto r = journal->finish_run(*run_id, rep.outcome, rep.message); !r)
    std::cerr << "ypsrig: journal: " << r.error().describe() << "\n";
  for (drivers::Device* d : {static_cast<drivers::Device*>(devices.ccd.get()),
                             static_cast<drivers::Device*>(devices.leds.get()),
                             static_cast<drivers::Device*>(devices.stage.get())})
    if (d->state() == drivers::LifecycleState::kActive) (void)d->deactivate();

  auto summary = journal->run(*run_id);
  const std::string record =
      (fs::path(a.out) / ("run-" + std::to_string(*run_id) + ".json")).string();
  if (summary) {
    rig::AtomicOutput out(record);
    out.stream() << record_json(*summary, rep, exec).dump(2) << "\n";
    out.commit();
  }
  if (a.batch) {
    std::cout << "outcome=" << to_string(rep.outcome) << " marginal=" << (rep.marginal() ? 1 : 0)
              << " run=" << *run_id << " journal=" << db << " record=" << record << "\n";
  } else {
    std::cout << "\n"
              << proc.name << " on " << desc.name << ": " << to_string(rep.outcome)
              << (rep.marginal() ? " (marginal)" : "")
              << (rep.message.empty() ? "" : "  -- " + rep.message) << "\n"
              << "record:  " << record << "\njournal: " << db << " (run " << *run_id << ")\n";
  }
  return exit_for(rep.outcome);
}

}  // namespace

void add_run_command(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("run", "Run a procedure on a rig");
  auto a = std::make_shared<RunArgs>();
  cmd->add_option("PROCEDURE", a->procedure, "procedure file")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--rig", a->rig, "rig file")->required()->check(CLI::ExistingFile);
  cmd->add_option("--serial", a->serial, "serial number of the unit (answers the serial prompt)");
  cmd->add_option("--out", a->out, "directory for the journal and the run record")
      ->capture_default_str();
  cmd->add_option("--db", a->db, "journal database (default OUT/journal.db)");
  cmd->add_option("--station", a->station, "station name for the record")->capture_default_str();
  cmd->add_option("--operator", a->operator_name, "operator for the record");
  cmd->add_option("--answer", a->answers, "answer a prompt: KEY=VALUE (repeatable)");
  cmd->add_flag("--batch", a->batch, "no progress output; prompts only from --serial/--answer");
  cmd->add_option("--calibration", a->calibration,
                  "calibration file: measure with this sensor model instead of the rig's nominal")
      ->check(CLI::ExistingFile);
  cmd->add_option("--resume", a->resume,
                  "continue run RUN of the journal (same procedure and rig): its poses are taken "
                  "from the journal, the stage moves only for the rest; recorded as a new run");
  cmd->add_option("--journal-sync", a->journal_sync,
                  "journal durability of each committed pose: full (survives a power cut, "
                  "fsync per pose) or normal (survives a crash of ypsrig only, faster)")
      ->check(CLI::IsMember({"full", "normal"}))
      ->capture_default_str();
  cmd->callback([a, &exit_code] { exit_code = guarded([&] { return run_command(*a); }); });
}

}  // namespace ypsrig::cli
