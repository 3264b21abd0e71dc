#include "ypsrig/rig/session/run_session.hpp"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include "run_files.hpp"
#include "ypsrig/drivers/clock.hpp"
#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/reports/writers.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/engine/resume.hpp"
#include "ypsrig/rig/journal/run_models.hpp"
#include "ypsrig/rig/operator_text.hpp"
#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/procedure/pose_plan.hpp"
#include "ypsrig/rig/report_loader.hpp"

namespace ypsrig::rig {

namespace {

namespace fs = std::filesystem;
using engine::Outcome;
using namespace session_files;

// The command-line option that carries the answer filling `key`, and how.
std::string answer_option(const std::string& key) {
  return key == "serial" ? "--serial" : key == "operator" ? "--operator" : "--answer " + key;
}
std::string answer_usage(const std::string& key) {
  return key == "serial"     ? "--serial SN"
         : key == "operator" ? "--operator NAME"
                             : "--answer " + key + "=VALUE";
}

// Operator text given with the request: ConfigError unless it is acceptable
// (operator_text.hpp).
void check_operator_text(const std::string& option, const std::string& value) {
  if (auto why = operator_text_problem(value))
    throw ConfigError(kCommandLine, option, printable(value),
                      "printable UTF-8 text (" + *why + ")");
}

// The prompts of a procedure, in run order (groups included).
void collect_prompts(const std::vector<procedure::Step>& steps,
                     std::vector<const procedure::Step*>& out) {
  for (const auto& s : steps) {
    if (std::holds_alternative<procedure::PromptStep>(s.body)) out.push_back(&s);
    if (const auto* g = std::get_if<procedure::GroupStep>(&s.body)) collect_prompts(g->steps, out);
  }
}

std::string prompt_key(const procedure::Step& step, const procedure::PromptStep& p) {
  return p.into.empty() ? step.name : p.into;
}

// Before anything is recorded: every prompt answered in the request is
// checked against its pattern (a mistyped serial is bad input, not a unit
// that failed), a prompt with no answer when nobody can be asked is refused
// naming the option that answers it, and the prompts that fill the run's
// identity (serial, operator, station) are asked now, so the record carries
// them from its start. Other prompts are asked by the sequencer at their place.
void settle_answers(const procedure::Procedure& proc, std::map<std::string, std::string>& answers,
                    bool batch, Operator* op) {
  std::vector<const procedure::Step*> prompts;
  for (const auto* sec : {&proc.setup, &proc.main, &proc.teardown}) collect_prompts(*sec, prompts);
  for (const auto* step : prompts) {
    const auto& p = std::get<procedure::PromptStep>(step->body);
    const std::string key = prompt_key(*step, p);
    const std::string asked = "an answer to the prompt '" + p.text + "' at " + step->where.str();
    if (auto it = answers.find(key); it != answers.end()) {
      if (auto why = answer_problem(it->second, p.pattern))
        throw ConfigError(kCommandLine, answer_option(key), printable(it->second),
                          asked + " (this one " + *why + ")");
      continue;
    }
    if (batch || !op)
      throw ConfigError(kCommandLine, answer_option(key), "",
                        asked + " (" + (batch ? "--batch asks nothing" : "no operator to ask") +
                            ": pass " + answer_usage(key) + ")");
    if (key != "serial" && key != "operator" && key != "station") continue;
    const auto typed = op->ask({step->name, key, p.text, p.pattern}, nullptr);
    if (!typed) throw ConfigError({"standard input", 0, 0}, key, "", asked + " (end of input)");
    if (auto why = answer_problem(*typed, p.pattern))
      throw ConfigError({"standard input", 0, 0}, key, printable(*typed),
                        asked + " (this one " + *why + ")");
    answers[key] = *typed;
  }
}

std::string join_lines(const std::vector<ConfigError>& errors) {
  std::string out;
  for (const auto& e : errors) out += (out.empty() ? "" : "\n") + std::string(e.what());
  return out;
}

// The steps as they will run, with the poses of each attempt.
void plan_steps(const std::vector<procedure::Step>& steps, const std::string& section,
                const std::string& group, const procedure::StageEnvelope& env,
                std::vector<PlannedStep>& out) {
  for (const auto& s : steps) {
    PlannedStep p{s.name, s.kind(), section, group, 0};
    if (const auto* m = std::get_if<procedure::MeasureStep>(&s.body))
      p.poses = static_cast<std::int64_t>(procedure::expand(m->poses, env, 0).size()) * m->repeat;
    if (const auto* r = std::get_if<procedure::RegisterStep>(&s.body))
      p.poses = static_cast<std::int64_t>(procedure::expand(r->poses, env, 0).size());
    if (const auto* c = std::get_if<procedure::CalibrateStep>(&s.body))
      p.poses = static_cast<std::int64_t>(procedure::expand(c->poses, env, 0).size());
    if (const auto* v = std::get_if<procedure::SurveyStep>(&s.body))
      p.poses = static_cast<std::int64_t>(procedure::expand(v->poses, env, 0).size());
    out.push_back(p);
    if (const auto* g = std::get_if<procedure::GroupStep>(&s.body))
      plan_steps(g->steps, section, group + "." + s.name, env, out);
  }
}

// The tightest upper limit of the measurements of `metric` (measure steps).
std::optional<double> upper_limit(const procedure::Procedure& proc, const std::string& metric) {
  std::optional<double> best;
  const auto visit = [&](const auto& self, const std::vector<procedure::Step>& steps) -> void {
    for (const auto& s : steps) {
      if (const auto* m = std::get_if<procedure::MeasureStep>(&s.body))
        for (const auto& spec : m->measurements)
          if (spec.metric == metric && spec.limits.max)
            best = best ? std::min(*best, *spec.limits.max) : *spec.limits.max;
      if (const auto* g = std::get_if<procedure::GroupStep>(&s.body)) self(self, g->steps);
    }
  };
  for (const auto* sec : {&proc.setup, &proc.main, &proc.teardown}) visit(visit, *sec);
  return best;
}

}  // namespace

struct RunSession::State {
  RunRequest request;
  RunHooks hooks;
  engine::RunControl own_control;
  engine::RunControl* control = &own_control;
  procedure::Procedure procedure;
  RigDescription desc;
  std::optional<CalibrationFile> calibration;
  std::string calibration_path;
  std::vector<QualificationNote> qualification_notes;  // logged once the run is recorded
  RigDevices devices;
  std::unique_ptr<engine::HardwareExecutor> exec;
  std::map<std::string, std::string> answers;
  std::string db;
  std::optional<journal::Journal> journal;
  journal::RunIdentity id;
  journal::RunId run = 0;
  std::optional<engine::ResumePlan> resume;
  RunLock lock;
  std::vector<PlannedStep> steps;
  bool ran = false;
  // Where the run is, for activity events (run thread only).
  std::string step;
  std::int64_t poses_done = 0, poses = 0;

  // Loads and checks everything; nothing is created. Throws ConfigError.
  // Returns the problems of a procedure that does not fit (bad input) or "".
  std::string load();
  // The journal, the identity, resume: the run is recorded from here on.
  Result<void> record();
  engine::SequencerOptions sequencer_options();
  RunFinished finished(const RunResult& r) const;
  // A procedure that writes a qualification: written when the run passed
  // (ERROR when it cannot be), logged either way.
  void write_qualification(engine::RunReport& report);
};

std::string RunSession::State::load() {
  const RunRequest& a = request;
  for (const auto& [key, value] : a.answers) {
    check_operator_text(answer_option(printable(key)), key);
    check_operator_text(answer_option(printable(key)), value);
  }
  check_operator_text("--station", a.station);
  answers = a.answers;
  std::error_code ec;
  if (fs::exists(a.out, ec) && !fs::is_directory(a.out, ec))
    throw ConfigError(kCommandLine, "--out", printable(a.out), "a folder (it is a file)");
  db = a.db.empty() ? (fs::path(a.out) / "journal.db").string() : a.db;
  if (fs::is_directory(db, ec))
    throw ConfigError(kCommandLine, "--db", db, "a journal file (it is a folder)");
  if (!a.resume.empty() && !fs::exists(db, ec))
    throw ConfigError(
        kCommandLine, "--resume", a.resume,
        "a run of an existing journal (" + db + " does not exist: there is nothing to resume)");

  auto parsed = procedure::parse_procedure_file(a.procedure);
  if (!parsed.errors.empty()) return join_lines(parsed.errors);
  procedure = std::move(parsed.procedure);
  desc = load_rig_file(a.rig);
  devices = build_rig(desc, a.rig_options);
  // The calibration measured with: the request's, else the rig file's
  // `calibration:`, else none (the nominal sensor).
  calibration = desc.calibration;
  calibration_path = desc.calibration_file;
  if (!a.calibration.empty()) {
    calibration = load_calibration_file(a.calibration);
    calibration_path = a.calibration;
    if (calibration->sensor.size() != desc.sensor.size())
      throw ConfigError(
          {a.calibration, 0, 0}, "units", std::to_string(calibration->sensor.size()),
          "as many units as the rig's sensor (" + std::to_string(desc.sensor.size()) + ")");
  }
  // After build_rig: a simulated rig's truth stays the rig file's; the model
  // takes the qualification's LEDs.
  qualification_notes = use_qualification(procedure, a.qualification, desc, id);
  engine::PathOptions path;
  path.output_dir = a.out;
  path.source = db;
  path.on_step_timing = [this](const engine::StepTiming& t) {
    if (hooks.observer) hooks.observer->step_timing(t);
  };
  exec = std::make_unique<engine::HardwareExecutor>(
      engine::Devices{*devices.stage, *devices.leds, *devices.ccd, *devices.clock},
      engine::RigModel::from(desc, calibration, line_set_readout(desc, devices)), path);
  const auto env = exec->envelope();
  if (const auto problems = procedure::check_against_rig(procedure, env); !problems.empty())
    return join_lines(problems);
  settle_answers(procedure, answers, a.batch, hooks.op);
  plan_steps(procedure.setup, "setup", "setup", env, steps);
  plan_steps(procedure.main, "main", "main", env, steps);
  plan_steps(procedure.teardown, "teardown", "teardown", env, steps);
  return "";
}

Result<void> RunSession::State::record() {
  const RunRequest& a = request;
  // A refusal from here to the run's first record still leaves nothing
  // behind (CreatedPaths).
  CreatedPaths created;
  created.folder(a.out, "--out");
  if (!a.db.empty() && fs::path(db).has_parent_path())
    created.folder(fs::path(db).parent_path().string(), "--db");
  created.file(db);
  auto j = journal::Journal::open(db, a.durability);
  if (!j)
    throw ConfigError(
        kCommandLine, "--db", db,
        "a ypsrig journal (SQLite) ypsrig can open and write (" + j.error().describe() + ")");
  journal.emplace(std::move(*j));
  const auto answer = [&](const char* key, const std::string& otherwise) {
    const auto it = answers.find(key);
    return it == answers.end() ? otherwise : it->second;
  };
  id.procedure_name = procedure.name;
  id.procedure_version = procedure.version;
  id.serial = answer("serial", "");
  id.station = answer("station", a.station);
  id.operator_name = answer("operator", "");
  id.software_version = YPSRIG_VERSION;
  id.procedure_path = absolute_or_empty(a.procedure);
  id.procedure_sha256 = sha_or_empty(a.procedure);
  id.rig_path = absolute_or_empty(a.rig);
  id.rig_sha256 = sha_or_empty(a.rig);
  id.sensor_path = absolute_or_empty(desc.sensor_file);
  id.sensor_sha256 = sha_or_empty(desc.sensor_file);
  id.calibration_date = calibration ? calibration->created : "";
  id.command_line =
      !a.command_line.empty()
          ? a.command_line
          : "ypsrig run " + a.procedure + " --rig " + a.rig +
                (a.calibration.empty() ? "" : " --calibration " + a.calibration) +
                (a.qualification.empty() ? "" : " --qualification " + a.qualification);
  // Every pose is journaled with the rig's state token when the rig has one
  // (simulated rigs), so that a resume continues exactly.
  exec->set_rig_state(devices.state.get());
  // Resume: the earlier run's poses are replayed from the journal (the same
  // procedure and rig file, checked by hash); the new run records them again
  // and measures only what follows the resume point.
  if (!a.resume.empty()) {
    auto plan = engine::plan_resume(*journal, a.resume, id, sha_or_empty(calibration_path));
    if (!plan)
      return plan.error().code == ErrorCode::kInvalidArgument
                 ? fail(ErrorCode::kInvalidArgument, plan.error().message)
                 : fail(plan.error().code, plan.error().describe());
    if (RunLock::held_by_another(RunLock::path(db, plan->from)))
      return fail(ErrorCode::kInvalidArgument,
                  "--resume " + std::to_string(plan->from) + ": run " + std::to_string(plan->from) +
                      " is still running (its process holds " + RunLock::path(db, plan->from) +
                      "); stop it first");
    resume = std::move(*plan);
    exec->set_replay(std::move(resume->replay));
    id.command_line += " --resume " + std::to_string(resume->from);
  }
  auto run_id = resume ? journal->begin_resumed_run(id, resume->from) : journal->begin_run(id);
  if (!run_id) return fail(run_id.error().code, run_id.error().describe());
  run = *run_id;
  created.keep();
  lock.hold(RunLock::path(db, run));
  if (auto r = journal_what_the_run_uses(*journal, run, a.procedure, a.rig, desc, calibration,
                                         calibration_path);
      !r) {
    (void)journal->finish_run(run, Outcome::kError, r.error().describe());
    return fail(r.error().code, r.error().describe());
  }
  for (const auto& n : qualification_notes)
    if (auto r = journal->add_log(run, {"", 0, n.level, "", 0, n.message}); !r) {
      (void)journal->finish_run(run, Outcome::kError, r.error().describe());
      return fail(r.error().code, r.error().describe());
    }
  return {};
}

void RunSession::State::write_qualification(engine::RunReport& report) {
  const auto& policy = procedure.qualification;
  if (policy.writes.empty()) return;
  const auto log = [&](journal::LogLevel level, const std::string& m) {
    (void)journal->add_log(run, {"", 0, level, "", 0, m});
  };
  if (report.outcome != Outcome::kPass) {
    log(journal::LogLevel::kWarning, "no rig qualification written: the run did not pass");
    return;
  }
  const fs::path file = fs::path(request.out) / policy.writes;
  try {
    const auto summary = journal->run(run);
    const auto q = qualification_of_run(procedure, desc, id, summary ? summary->uuid : "", run, db,
                                        calibration_path, exec->model(), report, utc_now_millis());
    AtomicOutput out(file.string());
    out.stream() << qualification_file_text(q);
    out.commit();
    if (auto r = journal->add_attachment(
            run,
            journal::file_attachment("qualification-written", file.string(), "application/yaml"));
        !r)
      throw std::runtime_error(r.error().describe());
    log(journal::LogLevel::kInfo,
        "rig qualification written to " + file.string() + ", valid until " + q.valid_until_utc);
  } catch (const std::exception& e) {
    report.outcome = Outcome::kError;
    report.message = "cannot write the rig qualification " + file.string() + ": " + e.what();
    log(journal::LogLevel::kError, report.message);
  }
}

Result<std::unique_ptr<RunSession>> RunSession::open(const RunRequest& request,
                                                     const RunHooks& hooks) {
  auto s = std::make_unique<State>();
  s->request = request;
  s->hooks = hooks;
  if (hooks.control) s->control = hooks.control;
  try {
    if (auto problems = s->load(); !problems.empty())
      return fail(ErrorCode::kInvalidArgument, problems);
    if (hooks.recording) hooks.recording();
    if (auto r = s->record(); !r) return fail(r.error());
  } catch (const ConfigError& e) {
    return fail(ErrorCode::kInvalidArgument, e.what());
  } catch (const std::exception& e) {
    return fail(ErrorCode::kIo, e.what());
  }
  return std::unique_ptr<RunSession>(new RunSession(std::move(s)));
}

RunSession::RunSession(std::unique_ptr<State> state) : s_(std::move(state)) {}

RunSession::~RunSession() {
  if (s_ && s_->run != 0 && !s_->ran)
    (void)s_->journal->finish_run(s_->run, Outcome::kAborted, "closed before it ran");
}

void RunSession::request_terminate() {
  s_->control->request_terminate();
  if (s_->hooks.op) s_->hooks.op->cancel();
}

void RunSession::request_abort() {
  s_->control->request_abort();
  if (s_->hooks.op) s_->hooks.op->cancel();
}

journal::RunId RunSession::run_id() const {
  return s_->run;
}
const journal::RunIdentity& RunSession::identity() const {
  return s_->id;
}
const std::string& RunSession::journal_path() const {
  return s_->db;
}
journal::Journal& RunSession::journal() {
  return *s_->journal;
}
const RigDescription& RunSession::rig() const {
  return s_->desc;
}
const procedure::Procedure& RunSession::procedure() const {
  return s_->procedure;
}
const RigDevices& RunSession::devices() const {
  return s_->devices;
}

engine::SequencerOptions RunSession::State::sequencer_options() {
  engine::SequencerOptions opt;
  opt.answers = answers;
  opt.batch = request.batch;
  RunObserver* obs = hooks.observer;
  const auto activity = [this, obs](const engine::Activity& a, std::string text) {
    if (!obs) return;
    ActivityEvent e{a.kind, step, 0, 0, a.led, "", std::move(text)};
    if (poses > 0 && a.kind != engine::ActivityKind::kPrompt &&
        a.kind != engine::ActivityKind::kWaiting && a.kind != engine::ActivityKind::kHoming) {
      e.pose = std::min(poses_done + 1, poses);
      e.poses = poses;
    }
    if (a.led >= 0 && static_cast<std::size_t>(a.led) < desc.leds.leds.size())
      e.led_name = desc.leds.leds[static_cast<std::size_t>(a.led)].name;
    obs->activity(e);
  };
  if (hooks.op && !request.batch)
    opt.ask = [this, activity](const procedure::Step& s, const procedure::PromptStep& p,
                               const engine::SequencerOptions::Refused& refused) {
      activity({engine::ActivityKind::kPrompt, -1}, p.text);
      return hooks.op->ask({s.name, prompt_key(s, p), p.text, p.pattern}, refused);
    };
  opt.on_step_begin = [this, obs](const std::string& name) {
    step = name;
    poses_done = poses = 0;
    const auto it = std::find_if(steps.begin(), steps.end(),
                                 [&](const PlannedStep& p) { return p.name == name; });
    if (it != steps.end()) poses = it->poses;
    if (obs)
      obs->step_begins(
          {name, it == steps.end() ? "" : it->kind, it == steps.end() ? "" : it->section});
  };
  if (obs) opt.on_step = [obs](const engine::StepReport& r) { obs->step_ends(r); };
  opt.on_pose_progress = [this, obs](const engine::PoseProgress& p) {
    poses_done = p.done;
    poses = p.total;
    if (obs) obs->pose_committed({p, devices.clock->now()});
  };
  opt.on_activity = [activity](const engine::Activity& a) { activity(a, ""); };
  return opt;
}

RunFinished RunSession::State::finished(const RunResult& r) const {
  RunFinished f{run,
                r.report.outcome,
                r.report.marginal(),
                r.report.message,
                {},
                r.record_problem.empty() ? r.record_path : ""};
  for (const auto& s : r.report.steps) {
    if (!s.counts) continue;
    for (const auto& m : s.measurements)
      if (!m.verdict.pass)
        f.failed.push_back(
            {s.step, m.spec.name, m.spec.unit, m.value, procedure::log_text(m.spec.limits)});
  }
  return f;
}

RunResult RunSession::run() {
  State& s = *s_;
  if (s.ran) throw std::logic_error("RunSession::run() called twice");
  s.ran = true;
  RunResult out;
  out.run = s.run;
  out.journal_path = s.db;
  out.record_path = (fs::path(s.request.out) / ("run-" + std::to_string(s.run) + ".json")).string();
  const auto error = [&](const std::string& message) {
    out.report.outcome = Outcome::kError;
    out.report.message = message;
    if (auto r = s.journal->finish_run(s.run, Outcome::kError, message); !r)
      out.journal_problem = r.error().describe();
  };
  bool started = false;
  try {
    ActiveRig active(s.devices, *s.exec);
    if (s.hooks.observer) {
      RunStarted e{s.id,
                   s.run,
                   s.db,
                   out.record_path,
                   s.desc.name,
                   std::nullopt,
                   0,
                   false,
                   s.steps,
                   upper_limit(s.procedure, "position_error_mm"),
                   upper_limit(s.procedure, "attitude_error_deg"),
                   s.devices.clock.get(),
                   dynamic_cast<const drivers::SimClock*>(s.devices.clock.get()) != nullptr};
      if (s.resume) {
        e.resumed_from = s.resume->from;
        e.replayed_poses = s.resume->poses;
        e.exact_resume = s.resume->tokens && s.devices.state;
      }
      started = true;
      s.hooks.observer->run_started(e);
    }
    if (auto r = active.bring_up(); !r) {
      error("cannot bring the rig up: " + r.error().describe());
    } else {
      out.brought_up = true;
      engine::Sequencer seq(s.procedure, *s.exec, *s.devices.clock, *s.control, &*s.journal, s.run);
      out.report = seq.run(s.sequencer_options());
      active.safe_state_reached();  // the sequencer's last act on every exit
      s.write_qualification(out.report);
      if (auto f = s.journal->finish_run(s.run, out.report.outcome, out.report.message); !f)
        out.journal_problem = f.error().describe();
    }
  } catch (const std::exception& e) {  // the devices are safe already (ActiveRig)
    error(std::string("unexpected error: ") + e.what());
  } catch (...) {
    error("unexpected error (not a std::exception)");
  }
  // The canonical record, byte-identical to `ypsrig report RUN --format json`.
  try {
    if (auto rec = load_record(*s.journal, s.run)) {
      AtomicOutput file(out.record_path);
      file.stream() << reports::to_json(*rec);
      file.commit();
      out.record = std::move(*rec);
    } else {
      out.record_problem = rec.error().describe();
    }
  } catch (const std::exception& e) {
    out.record_problem = e.what();
  }
  if (started) try {
      s.hooks.observer->run_finished(s.finished(out));
    } catch (const std::exception&) {
      // The run is closed and recorded; a display's failure changes nothing.
    }
  return out;
}

ActiveRig::ActiveRig(RigDevices& devices, engine::HardwareExecutor& executor)
    : devices_(devices), executor_(executor) {}

Result<void> ActiveRig::bring_up() {
  return executor_.bring_up();
}

void ActiveRig::safe_state_reached() {
  safe_ = true;
}

ActiveRig::~ActiveRig() {
  if (!safe_) executor_.safe_state();
  for (drivers::Device* d : {static_cast<drivers::Device*>(devices_.ccd.get()),
                             static_cast<drivers::Device*>(devices_.leds.get()),
                             static_cast<drivers::Device*>(devices_.stage.get())})
    if (d && d->state() == drivers::LifecycleState::kActive) (void)d->deactivate();
}

}  // namespace ypsrig::rig
