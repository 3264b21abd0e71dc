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
#include <cstdlib>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>

#include "cli.hpp"
#include "console.hpp"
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
#include "ypsrig/rig/operator_text.hpp"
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

// "SIGINT", "SIGTERM", ... (glibc's abbreviation).
std::string signal_name(int sig) {
  const char* abbrev = sigabbrev_np(sig);
  return abbrev ? std::string("SIG") + abbrev : "signal " + std::to_string(sig);
}

// Stop requests by signal: SIGINT (Ctrl-C), SIGTERM, SIGHUP (the operator's
// terminal hung up) and SIGQUIT (Ctrl-\) alike. Once: terminate (the
// current step stops, teardown runs, the run is recorded ABORTED); twice:
// abort (straight to the safe state, no teardown). Until recording() nothing
// exists on disk and no device is up (validation, planning, the identity
// prompts), so a stop then ends the process at once: exit 3, nothing
// created, however long a check would still take. The signals are taken by a
// thread with sigwait, so no handler and no global state is involved.
class StopSignals {
 public:
  explicit StopSignals(rig::engine::RunControl& control) {
    sigemptyset(&set_);
    for (int s : {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1}) sigaddset(&set_, s);
    pthread_sigmask(SIG_BLOCK, &set_, &old_);
    thread_ = std::thread([this, &control] {
      for (int presses = 0;;) {
        int sig = 0;
        if (sigwait(&set_, &sig) != 0 || sig == SIGUSR1) return;
        std::lock_guard lock(mutex_);
        if (!recording_) {
          std::cerr << "\nypsrig: " << signal_name(sig)
                    << ": stopped before the run started; nothing was recorded\n";
          std::_Exit(kExitAborted);
        }
        if (++presses == 1) {
          std::cerr << "\nypsrig: " << signal_name(sig)
                    << ": stopping after the current operation (teardown runs); again to abort\n";
          control.request_terminate();
        } else {
          std::cerr << "\nypsrig: " << signal_name(sig) << ": aborting\n";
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

  // From here on the run is being recorded: a stop is the run's to honour.
  void recording() {
    std::lock_guard lock(mutex_);
    recording_ = true;
  }

 private:
  sigset_t set_{}, old_{};
  std::mutex mutex_;
  bool recording_ = false;  // guarded by mutex_
  std::thread thread_;
};

// What a refused run created is removed again: folders it made for --out (or
// --db) while still empty, a journal file it made. Nothing else is touched.
class CreatedPaths {
 public:
  // Creates `dir` and its missing parents; ConfigError (exit 2) when that is
  // impossible or ypsrig cannot write there.
  void folder(const std::string& dir, const std::string& option) {
    std::error_code ec;
    for (fs::path p = fs::absolute(dir, ec); !p.empty() && !fs::exists(p, ec);
         p = p.parent_path()) {
      folders_.push_back(p);  // deepest first
      if (p == p.parent_path()) break;
    }
    if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
      throw rig::ConfigError({"command line", 0, 0}, option, dir, "a folder (it is a file)");
    fs::create_directories(dir, ec);
    if (ec)
      throw rig::ConfigError({"command line", 0, 0}, option, dir,
                             "a folder ypsrig can create (" + ec.message() + ")");
    if (::access(dir.c_str(), W_OK | X_OK) != 0)
      throw rig::ConfigError({"command line", 0, 0}, option, dir,
                             "a folder ypsrig can write to (" + std::string(strerror(errno)) + ")");
  }
  // `file` is about to be created unless it exists.
  void file(const std::string& file) {
    std::error_code ec;
    if (!fs::exists(file, ec)) files_.push_back(file);
  }
  // The run is recorded: everything stays.
  void keep() {
    folders_.clear();
    files_.clear();
  }
  CreatedPaths() = default;
  CreatedPaths(const CreatedPaths&) = delete;
  CreatedPaths& operator=(const CreatedPaths&) = delete;
  ~CreatedPaths() {
    std::error_code ec;
    for (const auto& f : files_)
      for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(f + suffix, ec);
    for (const auto& d : folders_) fs::remove(d, ec);  // only empty ones go
  }

 private:
  std::vector<fs::path> folders_;
  std::vector<std::string> files_;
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

// Operator text given on the command line: ConfigError (exit 2) unless it is
// acceptable (operator_text.hpp).
void check_operator_text(const std::string& option, const std::string& value) {
  if (auto why = rig::operator_text_problem(value))
    throw rig::ConfigError({"command line", 0, 0}, option, rig::printable(value),
                           "printable UTF-8 text (" + *why + ")");
}

// How often an operator at a terminal is asked again for an answer it
// refuses (a script feeding stdin is asked once).
constexpr int kPromptAsks = 5;

// The prompts of a procedure, in run order (groups included).
void collect_prompts(const std::vector<rig::procedure::Step>& steps,
                     std::vector<const rig::procedure::Step*>& out) {
  for (const auto& s : steps) {
    if (std::holds_alternative<rig::procedure::PromptStep>(s.body)) out.push_back(&s);
    if (const auto* g = std::get_if<rig::procedure::GroupStep>(&s.body))
      collect_prompts(g->steps, out);
  }
}

// The command-line option that answers the prompt filling `key`, and how.
std::string answer_option(const std::string& key) {
  return key == "serial" ? "--serial" : key == "operator" ? "--operator" : "--answer " + key;
}
std::string answer_usage(const std::string& key) {
  return key == "serial"     ? "--serial SN"
         : key == "operator" ? "--operator NAME"
                             : "--answer " + key + "=VALUE";
}

// Before anything is recorded: every prompt answered on the command line is
// checked against its pattern (a mistyped --serial is bad input, exit 2, not
// a unit that failed), a prompt with no answer in --batch is refused naming
// the option that answers it, and in an interactive run the prompts that
// fill the run's identity (serial, operator, station) are asked now, so the
// record carries them from its start; on a terminal a refused answer is
// asked again. Other prompts are asked by the sequencer at their place.
void settle_answers(const rig::procedure::Procedure& proc,
                    std::map<std::string, std::string>& answers, bool batch, bool terminal) {
  std::vector<const rig::procedure::Step*> prompts;
  for (const auto* sec : {&proc.setup, &proc.main, &proc.teardown}) collect_prompts(*sec, prompts);
  for (const auto* step : prompts) {
    const auto& p = std::get<rig::procedure::PromptStep>(step->body);
    const std::string key = p.into.empty() ? step->name : p.into;
    const std::string asked = "an answer to the prompt '" + p.text + "' at " + step->where.str();
    if (auto it = answers.find(key); it != answers.end()) {
      if (auto why = rig::answer_problem(it->second, p.pattern))
        throw rig::ConfigError({"command line", 0, 0}, answer_option(key),
                               rig::printable(it->second), asked + " (this one " + *why + ")");
      continue;
    }
    if (batch)
      throw rig::ConfigError({"command line", 0, 0}, answer_option(key), "",
                             asked + " (--batch asks nothing: pass " + answer_usage(key) + ")");
    if (key != "serial" && key != "operator" && key != "station") continue;
    const auto typed = rig::ask_operator(std::cin, &std::cerr, p.text, p.pattern,
                                         terminal ? kPromptAsks : 1, nullptr);
    if (!typed)
      throw rig::ConfigError({"standard input", 0, 0}, key, "", asked + " (end of input)");
    if (auto why = rig::answer_problem(*typed, p.pattern))
      throw rig::ConfigError({"standard input", 0, 0}, key, rig::printable(*typed),
                             asked + " (this one " + *why + ")");
    answers[key] = *typed;
  }
}

int run_command(const RunArgs& a) {
  // From the start, so that a stop at any moment is honoured: at once before
  // the run is recorded, with the safe state after.
  rig::engine::RunControl control;
  StopSignals stop(control);
  // A closed stdout or stderr (`ypsrig run ... | head -1`) must not stop a
  // run half-way: writes to it fail quietly and the run goes on.
  ::signal(SIGPIPE, SIG_IGN);
  // 1. Everything is validated before anything is created or touched.
  for (const auto& [option, value] :
       {std::pair<const char*, const std::string&>{"--serial", a.serial},
        {"--station", a.station},
        {"--operator", a.operator_name}})
    check_operator_text(option, value);
  std::map<std::string, std::string> answers;
  if (!a.serial.empty()) answers["serial"] = a.serial;
  if (!a.operator_name.empty()) answers["operator"] = a.operator_name;
  for (const auto& kv : a.answers) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0)
      throw rig::ConfigError({"command line", 0, 0}, "--answer", rig::printable(kv), "KEY=VALUE");
    check_operator_text("--answer " + rig::printable(kv.substr(0, eq)), kv);
    answers[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  std::error_code ec;
  if (fs::exists(a.out, ec) && !fs::is_directory(a.out, ec))
    throw rig::ConfigError({"command line", 0, 0}, "--out", rig::printable(a.out),
                           "a folder (it is a file)");
  const std::string db = a.db.empty() ? (fs::path(a.out) / "journal.db").string() : a.db;
  if (fs::is_directory(db, ec))
    throw rig::ConfigError({"command line", 0, 0}, "--db", db, "a journal file (it is a folder)");
  if (!a.resume.empty() && !fs::exists(db, ec))
    throw rig::ConfigError(
        {"command line", 0, 0}, "--resume", a.resume,
        "a run of an existing journal (" + db + " does not exist: there is nothing to resume)");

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
  for (const auto& l : desc.leds.leds) {
    model.leds_world_mm.push_back(l.position_world_mm);
    model.led_survey_mm.push_back(l.survey_uncertainty_mm.value_or(desc.uncertainty.led_survey_mm));
  }
  model.uncertainty = desc.uncertainty;
  model.T_flange_body = desc.mount.value_or(solver::Rigid{});
  model.T_world_base = desc.base.value_or(solver::Rigid{});
  model.motion = rig::stage_motion(desc);
  model.readout = rig::line_set_readout(desc, devices);
  rig::engine::PathOptions path_opt;
  path_opt.output_dir = a.out;
  path_opt.source = db;
  // Station time per pose step on the rig's clock against its lower bound.
  if (!a.batch)
    path_opt.on_step_timing = [](const rig::engine::StepTiming& t) {
      std::cout << fmt::format(
          "    {}: station time {} s for {} poses, lower bound {:.2f} s (travel + settle {:.2f} "
          "s, captures {:.2f} s){}; travel {:.2f} s in the {} order, {:.2f} s as drawn\n",
          t.step, std::isnan(t.achieved_s) ? "n/a (resumed)" : fmt::format("{:.2f}", t.achieved_s),
          t.poses, t.lower_bound_s, t.travel_bound_s, t.capture_s,
          std::isnan(t.achieved_s) || t.lower_bound_s <= 0
              ? ""
              : fmt::format(", ratio {:.3f}", t.achieved_s / t.lower_bound_s),
          t.planned_travel_s, t.ordered ? "visit" : "written", t.drawn_travel_s);
    };
  rig::engine::HardwareExecutor exec({*devices.stage, *devices.leds, *devices.ccd, *devices.clock},
                                     model, path_opt);
  const auto problems = rig::procedure::check_against_rig(proc, exec.envelope());
  if (!problems.empty()) {
    for (const auto& e : problems) std::cerr << e.what() << "\n";
    return kExitBadInput;
  }
  const bool terminal = ::isatty(STDIN_FILENO) != 0;
  settle_answers(proc, answers, a.batch, terminal);

  // 2. The journal and the run's identity. A refusal from here to the run's
  // first record still leaves nothing behind (CreatedPaths).
  stop.recording();
  CreatedPaths created;
  created.folder(a.out, "--out");
  if (!a.db.empty() && fs::path(db).has_parent_path())
    created.folder(fs::path(db).parent_path().string(), "--db");
  created.file(db);
  auto journal = rig::journal::Journal::open(db, a.journal_sync == "normal"
                                                     ? rig::journal::Durability::kProcessCrash
                                                     : rig::journal::Durability::kPowerLoss);
  if (!journal)
    throw rig::ConfigError(
        {"command line", 0, 0}, "--db", db,
        "a ypsrig journal (SQLite) ypsrig can open and write (" + journal.error().describe() + ")");
  rig::journal::RunIdentity id;
  id.procedure_name = proc.name;
  id.procedure_version = proc.version;
  id.serial = answers.count("serial") ? answers["serial"] : "";
  id.station = answers.count("station") ? answers["station"] : a.station;
  id.operator_name = answers.count("operator") ? answers["operator"] : "";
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
  created.keep();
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
  // Results on stdout, progress and prompts on stderr (console.hpp).
  const bool simulated = dynamic_cast<const drivers::SimClock*>(devices.clock.get()) != nullptr;
  RunConsole console(*devices.clock, simulated);
  rig::engine::SequencerOptions opt;
  opt.answers = answers;
  opt.batch = a.batch;
  opt.in = &std::cin;
  opt.out = &std::cerr;
  opt.prompt_asks = terminal ? kPromptAsks : 1;
  if (!a.batch) {
    opt.on_step_begin = [&](const std::string& step) { console.step_begins(step); };
    opt.on_step = [&](const rig::engine::StepReport& s) { console.step(s); };
    opt.on_pose = [&](const std::string& step, std::int64_t k, std::int64_t n) {
      console.pose(step, k, n);
    };
  }
  if (resume)
    std::cerr << "resuming run " << resume->from << " as run " << *run_id << ": " << resume->poses
              << " poses from the journal"
              << (resume->poses == 0 ? ""
                  : resume->tokens && devices.state
                      ? "; the rig's state is restored after them (exact resume)"
                      : "; the rig continues as it is (no state to restore)")
              << "\n";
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
  // Why a run did not pass, for a batch run's log too.
  if (rep.outcome != Outcome::kPass && !rep.message.empty())
    std::cerr << "ypsrig: " << rep.message << "\n";
  if (a.batch) {
    std::cout << "outcome=" << to_string(rep.outcome) << " marginal=" << (rep.marginal() ? 1 : 0)
              << " run=" << *run_id << " journal=" << db << " record=" << record << "\n";
  } else {
    const bool colour = colour_for(STDOUT_FILENO);
    std::cout << "\n"
              << proc.name << " on " << desc.name << ": "
              << paint(std::string(to_string(rep.outcome)) + (rep.marginal() ? " (marginal)" : ""),
                       rep.outcome, rep.marginal(), colour)
              << "  (" << console.elapsed() << ")"
              << (rep.message.empty() ? "" : "  -- " + rep.message) << "\n"
              << "record:  " << record << "\njournal: " << db << " (run " << *run_id << ")\n";
  }
  std::cout.flush();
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
