// `ypsrig run PROCEDURE --rig RIG ...` — a run of a procedure on a rig: the
// one place where concrete devices (rig_factory) meet the sequencer.
//
// Order: load and validate the procedure and the rig; check every pose
// against the soft limits and the field of view (all before the stage
// moves); open the journal and record the run's identity; bring the devices
// up; run; record the outcome; write the run record (the canonical record
// from the journal, as `ypsrig report RUN --format json`); devices back to safe.
// Exit codes: 0 PASS, 1 FAIL, 2 bad input, 3 ERROR or ABORTED.
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>

#include "cli.hpp"
#include "ypsrig/reports/writers.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/engine/resume.hpp"
#include "ypsrig/rig/engine/sequencer.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/journal/run_models.hpp"
#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/procedure/pose_plan.hpp"
#include "ypsrig/rig/report_loader.hpp"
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
  std::string resume;                 // RUN or "last"; "" = a new run
  std::string journal_sync = "full";  // full: power-loss durable; normal: process crash only
  std::string push;                   // results server to forward to after the run ("" = none)
};

std::string sha_or_empty(const std::string& path) {
  if (path.empty()) return "";
  auto h = rig::journal::sha256_file(path);
  return h ? *h : "";
}

// Input files are recorded by absolute path (traceability: the record names
// the file wherever it is read); "" stays "".
std::string absolute_or_empty(const std::string& path) {
  if (path.empty()) return "";
  std::error_code ec;
  const auto p = fs::absolute(path, ec);
  return ec ? path : p.lexically_normal().string();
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

// The lock a live run holds on DB.run-N.lock (flock: the kernel releases it
// when the process ends, kill -9 and power cut included), so that a resume of
// a run whose process still runs, which would drive the rig twice, is
// refused. The file is removed when the run ends normally; a killed run's is
// left unlocked, and removed by the resume.
class RunLock {
 public:
  static std::string path(const std::string& db, rig::journal::RunId run) {
    return db + ".run-" + std::to_string(run) + ".lock";
  }
  // Takes the lock of a new run. Not being able to create the file (a
  // read-only folder) does not stop the run: there is then nothing to guard.
  void hold(const std::string& file) {
    fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ >= 0 && ::flock(fd_, LOCK_EX | LOCK_NB) == 0) {
      path_ = file;
      return;
    }
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  // True when a live process holds `file`; a stale (unlocked) file is removed.
  static bool held_by_another(const std::string& file) {
    const int fd = ::open(file.c_str(), O_RDWR | O_CLOEXEC);
    if (fd < 0) return false;  // none: the run ended, or an older ypsrig ran it
    const bool held = ::flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK;
    if (!held) ::unlink(file.c_str());
    ::close(fd);
    return held;
  }
  RunLock() = default;
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;
  ~RunLock() {
    if (fd_ < 0) return;
    ::unlink(path_.c_str());
    ::close(fd_);
  }

 private:
  int fd_ = -1;
  std::string path_;
};

// What the run measures with, into the journal before the first pose: the
// sensor model (calibration or nominal), the rig's X and Y, the LEDs, the
// files (hashed), so that its record is rebuilt from the journal alone.
Result<void> journal_what_the_run_uses(rig::journal::Journal& j, rig::journal::RunId run,
                                       const RunArgs& a, const rig::RigDescription& desc,
                                       const std::optional<rig::CalibrationFile>& calibration,
                                       const std::string& calibration_path) {
  namespace jr = rig::journal;
  const std::string calibration_sha = sha_or_empty(calibration_path);
  if (auto r = j.add_sensor_model(
          run, calibration
                   ? jr::calibration_file_record(*calibration, calibration_path, calibration_sha)
                   : jr::rig_sensor_record(desc.sensor, desc.sensor_file,
                                           sha_or_empty(desc.sensor_file)));
      !r)
    return r;
  const auto rig_xy = jr::placement_record("rig", "", 0, desc.mount.value_or(solver::Rigid{}),
                                           desc.base.value_or(solver::Rigid{}), std::nan(""));
  if (auto r = j.add_placement(run, rig_xy); !r) return r;
  std::vector<jr::LedRecord> leds;
  for (std::size_t i = 0; i < desc.leds.leds.size(); ++i) {
    const auto& p = desc.leds.leds[i].position_world_mm;
    leds.push_back({static_cast<int>(i), desc.leds.leds[i].name, {p.x(), p.y(), p.z()}});
  }
  if (auto r = j.set_leds(run, leds); !r) return r;
  for (const auto& [name, path] : {std::pair<std::string, std::string>{"procedure", a.procedure},
                                   {"rig", a.rig},
                                   {"sensor", desc.sensor_file},
                                   {"calibration", calibration_path}}) {
    if (path.empty()) continue;
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    if (auto r =
            j.add_attachment(run, {name, absolute_or_empty(path), "application/yaml",
                                   sha_or_empty(path), ec ? -1 : static_cast<std::int64_t>(size)});
        !r)
      return r;
  }
  return {};
}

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
  if (!a.push.empty())
    if (auto bad = check_push_url(a.push)) {
      std::cerr << "ypsrig: " << *bad << "\n";
      return kExitBadInput;
    }
  const auto& proc = parsed.procedure;
  const rig::RigDescription desc = rig::load_rig_file(a.rig);
  rig::RigDevices devices = rig::build_rig(desc);

  rig::engine::RigModel model;
  model.sensor = desc.sensor;
  model.nominal_sensor = desc.sensor;
  // The calibration measured with: --calibration, else the rig file's
  // `calibration:`, else none (the nominal sensor).
  std::optional<rig::CalibrationFile> calibration = desc.calibration;
  std::string calibration_path = desc.calibration_file;
  if (!a.calibration.empty()) {
    calibration = rig::load_calibration_file(a.calibration);
    calibration_path = a.calibration;
    if (calibration->sensor.size() != desc.sensor.size())
      throw rig::ConfigError(
          {a.calibration, 0, 0}, "units", std::to_string(calibration->sensor.size()),
          "as many units as the rig's sensor (" + std::to_string(desc.sensor.size()) + ")");
  }
  std::string calibration_date;
  if (calibration) {
    model.sensor = calibration->sensor;
    calibration_date = calibration->created;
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
  id.procedure_path = absolute_or_empty(a.procedure);
  id.procedure_sha256 = sha_or_empty(a.procedure);
  id.rig_path = absolute_or_empty(a.rig);
  id.rig_sha256 = sha_or_empty(a.rig);
  id.sensor_path = absolute_or_empty(desc.sensor_file);
  id.sensor_sha256 = sha_or_empty(desc.sensor_file);
  id.calibration_date = calibration_date;
  id.command_line = "ypsrig run " + a.procedure + " --rig " + a.rig +
                    (a.calibration.empty() ? "" : " --calibration " + a.calibration);
  // Every pose is journaled with the rig's state token when the rig has one
  // (simulated rigs), so that a resume continues exactly.
  exec.set_rig_state(devices.state.get());
  // Resume: the earlier run's poses are replayed from the journal (the same
  // procedure and rig file, checked by hash); the new run records them again
  // and measures only what follows the resume point, the rig's state given
  // back after the last replayed pose of each step.
  std::optional<rig::engine::ResumePlan> resume;
  if (!a.resume.empty()) {
    auto plan = rig::engine::plan_resume(*journal, a.resume, id, sha_or_empty(calibration_path));
    if (!plan) {
      if (plan.error().code != ErrorCode::kInvalidArgument)
        throw std::runtime_error(plan.error().describe());
      std::cerr << "ypsrig: " << plan.error().message << "\n";
      return kExitBadInput;
    }
    if (RunLock::held_by_another(RunLock::path(db, plan->from))) {
      std::cerr << "ypsrig: --resume " << plan->from << ": run " << plan->from
                << " is still running (its process holds " << RunLock::path(db, plan->from)
                << "); stop it first\n";
      return kExitBadInput;
    }
    resume = std::move(*plan);
    exec.set_replay(std::move(resume->replay));
    id.command_line += " --resume " + std::to_string(resume->from);
  }
  auto run_id = resume ? journal->begin_resumed_run(id, resume->from) : journal->begin_run(id);
  if (!run_id) throw std::runtime_error(run_id.error().describe());
  RunLock lock;
  lock.hold(RunLock::path(db, *run_id));
  if (auto r = journal_what_the_run_uses(*journal, *run_id, a, desc, calibration, calibration_path);
      !r)
    throw std::runtime_error(r.error().describe());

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
  if (resume)
    std::cout << "resuming run " << resume->from << " as run " << *run_id << ": " << resume->poses
              << " poses from the journal"
              << (resume->poses == 0 ? ""
                  : resume->tokens && devices.state
                      ? "; the rig's state is restored after them (exact resume)"
                      : "; the rig continues as it is (no state to restore)")
              << "\n"
              << std::flush;
  rig::engine::Sequencer seq(proc, exec, *devices.clock, control, &*journal, *run_id);
  const auto rep = seq.run(opt);
  if (auto r = journal->finish_run(*run_id, rep.outcome, rep.message); !r)
    std::cerr << "ypsrig: journal: " << r.error().describe() << "\n";
  for (drivers::Device* d : {static_cast<drivers::Device*>(devices.ccd.get()),
                             static_cast<drivers::Device*>(devices.leds.get()),
                             static_cast<drivers::Device*>(devices.stage.get())})
    if (d->state() == drivers::LifecycleState::kActive) (void)d->deactivate();

  // The canonical record, byte-identical to `ypsrig report RUN --format json`.
  const std::string record =
      (fs::path(a.out) / ("run-" + std::to_string(*run_id) + ".json")).string();
  if (auto rec = rig::load_record(*journal, *run_id)) {
    rig::AtomicOutput out(record);
    out.stream() << reports::to_json(*rec);
    out.commit();
  } else {
    std::cerr << "ypsrig: cannot write the record: " << rec.error().describe() << "\n";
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
  if (!a.push.empty()) push_after_run(*journal, a.push);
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
                  "continue run RUN of the journal, or the last one ('last'), after a crash or a "
                  "stop (same procedure and rig): its poses are taken from the journal, the "
                  "stage moves only for the rest; recorded as a new run. Refused for a run that "
                  "finished PASS or FAIL or was already resumed")
      ->type_name("RUN|last");
  cmd->add_option("--journal-sync", a->journal_sync,
                  "journal durability of each committed pose: full (survives a power cut, "
                  "fsync per pose) or normal (survives a crash of ypsrig only, faster)")
      ->check(CLI::IsMember({"full", "normal"}))
      ->capture_default_str();
  cmd->add_option("--push", a->push,
                  "after the run, forward the journal's finished runs to this results server "
                  "(postgresql://USER@HOST:PORT/DB); a failed push never fails the run");
  cmd->callback([a, &exit_code] { exit_code = guarded([&] { return run_command(*a); }); });
}

}  // namespace ypsrig::cli
