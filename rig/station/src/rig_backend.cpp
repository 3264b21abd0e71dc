#include "ypsrig/station/rig_backend.hpp"

#include <cmath>
#include <filesystem>
#include <set>

#include "ypsrig/foundation/digest.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/rig_factory.hpp"
#include "ypsrig/rig/session/run_session.hpp"

namespace ypsrig::station {

namespace {

namespace fs = std::filesystem;

std::string absolute(const std::string& path) {
  std::error_code ec;
  const auto p = fs::absolute(path, ec);
  return ec ? path : p.lexically_normal().string();
}

std::string sha_or_empty(const std::string& path) {
  auto h = sha256_file(path);
  return h ? *h : "";
}

// The pattern of the prompt that fills `key` ("" = none or any answer).
std::string prompt_pattern(const std::vector<rig::procedure::Step>& steps, const std::string& key) {
  for (const auto& s : steps) {
    if (const auto* p = std::get_if<rig::procedure::PromptStep>(&s.body))
      if (p->into == key) return p->pattern;
    if (const auto* g = std::get_if<rig::procedure::GroupStep>(&s.body))
      if (auto inner = prompt_pattern(g->steps, key); !inner.empty()) return inner;
  }
  return "";
}

// The operator's words where they say more than the engine's token
// (to_string(ActivityKind)): the pose, the LED.
std::string activity_text(const rig::ActivityEvent& a) {
  using rig::engine::ActivityKind;
  switch (a.kind) {
    case ActivityKind::kMoving:
      if (a.pose > 0) return "moving to pose " + std::to_string(a.pose);
      break;
    case ActivityKind::kCapturingDark:
      return "capturing";
    case ActivityKind::kFlashing:
      return a.led_name.empty() ? "LED " + std::to_string(a.led + 1) : "LED " + a.led_name;
    default:
      break;
  }
  return rig::engine::to_string(a.kind);
}

// RunSession's events as the station's.
class Relay final : public rig::RunObserver, public rig::Operator {
 public:
  Relay(RunEvents& events, const StartRequest& request) : events_(events), request_(request) {}

  void run_started(const rig::RunStarted& s) override {
    std::vector<PlannedStep> steps;
    for (const auto& p : s.steps) steps.push_back({p.name, p.kind});
    events_.planned(steps, s.position_limit_mm.value_or(std::nan("")),
                    s.attitude_limit_deg.value_or(std::nan("")));
  }
  void step_begins(const rig::StepBegins& s) override { events_.step_began(s.step); }
  void step_ends(const rig::engine::StepReport& r) override {
    events_.step_ended(r.step, r.outcome);
  }
  void pose_committed(const rig::PoseCommitted& p) override {
    if (p.pose.position_error_mm || p.pose.attitude_error_deg)
      events_.pose_error(p.pose.step, p.pose.done - 1,
                         p.pose.position_error_mm.value_or(std::nan("")),
                         p.pose.attitude_error_deg.value_or(std::nan("")));
    events_.pose_done(p.pose.step, p.pose.done, p.pose.total, std::nan(""));
  }
  void activity(const rig::ActivityEvent& a) override { events_.activity(activity_text(a)); }

  // The identity prompts take what the operator typed at the start; the
  // others are asked in the page.
  std::optional<std::string> ask(const rig::OperatorPrompt& p, const Refused&) override {
    if (p.key == "serial") return request_.serial;
    if (p.key == "operator") return request_.operator_name;
    return events_.ask({p.text, p.pattern, {}});
  }
  // The station ends a prompt in the page itself when it stops the run.
  void cancel() override {}

 private:
  RunEvents& events_;
  const StartRequest& request_;
};

}  // namespace

Result<std::unique_ptr<RigBackend>> RigBackend::open(const RigBackendOptions& o) {
  StationInfo info;
  try {
    const auto rig = rig::load_rig_file(o.rig);
    info.rig_path = absolute(o.rig);
    info.rig_sha256 = sha_or_empty(o.rig);
    info.rig_name = rig.name;
    const std::string cal_path = !o.calibration.empty() ? o.calibration : rig.calibration_file;
    if (!cal_path.empty()) {
      const auto cal = rig::load_calibration_file(cal_path);
      info.calibration_path = absolute(cal_path);
      info.calibration_sha256 = sha_or_empty(cal_path);
      info.calibration_created_utc = cal.created;
    }
    std::set<std::string> names;
    for (const auto& path : o.procedures) {
      const auto proc = rig::procedure::load_procedure(path);
      if (!names.insert(proc.name).second)
        return fail(ErrorCode::kInvalidArgument,
                    path + ": procedure '" + proc.name +
                        "' is offered twice (every --procedure needs its own name)");
      std::string pattern;
      for (const auto* section : {&proc.setup, &proc.main, &proc.teardown})
        if (pattern.empty()) pattern = prompt_pattern(*section, "serial");
      info.procedures.push_back({proc.name, absolute(path), pattern});
    }
  } catch (const rig::ConfigError& e) {
    return fail(ErrorCode::kInvalidArgument, e.what());
  }
  if (info.procedures.empty())
    return fail(ErrorCode::kInvalidArgument, "the station needs at least one --procedure");
  const std::string db = o.db.empty() ? (fs::path(o.out) / "journal.db").string() : o.db;
  auto backend = std::unique_ptr<RigBackend>(new RigBackend(o, std::move(info), db));
  backend->probe_devices();
  return backend;
}

RigBackend::RigBackend(RigBackendOptions options, StationInfo info, std::string journal_path)
    : options_(std::move(options)),
      journal_path_(std::move(journal_path)),
      info_(std::move(info)) {}

RigBackend::~RigBackend() = default;

void RigBackend::probe_devices() {
  std::vector<DeviceStatus> status;
  try {
    const auto desc = rig::load_rig_file(options_.rig);
    auto devices = rig::build_rig(desc);
    const std::pair<const char*, drivers::Device*> all[] = {
        {"stage", devices.stage.get()}, {"leds", devices.leds.get()}, {"ccd", devices.ccd.get()}};
    const std::string drivers[] = {rig::to_string(desc.stage.kind), rig::to_string(desc.leds.kind),
                                   rig::to_string(desc.ccd.kind)};
    for (std::size_t i = 0; i < 3; ++i) {
      auto r = all[i].second->configure();
      status.push_back(
          {all[i].first, bool(r), r ? drivers[i] : drivers[i] + ": " + r.error().describe()});
    }
  } catch (const std::exception& e) {
    status = {{"rig", false, e.what()}};
  }
  std::lock_guard lock(mutex_);
  info_.devices = std::move(status);
}

StationInfo RigBackend::info() {
  std::lock_guard lock(mutex_);
  return info_;
}

RunEnd RigBackend::run(const StartRequest& request, RunEvents& events) {
  rig::RunRequest r;
  {
    std::lock_guard lock(mutex_);
    for (const auto& p : info_.procedures)
      if (p.name == request.procedure) r.procedure = p.path;
    control_ = std::make_unique<rig::engine::RunControl>();
  }
  r.rig = options_.rig;
  r.calibration = options_.calibration;
  r.out = options_.out;
  r.db = journal_path_;
  r.station = options_.station;
  r.answers = {{"serial", request.serial}, {"operator", request.operator_name}};
  r.command_line = "ypsrig station serve (" + request.procedure + ")";
  r.rig_options.sim_clock_scale = options_.sim_clock_scale;
  Relay relay(events, request);
  rig::RunHooks hooks;
  hooks.op = &relay;
  hooks.observer = &relay;
  hooks.control = control_.get();
  RunEnd end;
  {
    auto session = rig::RunSession::open(r, hooks);
    if (!session) {
      end = {rig::journal::Outcome::kError, 0, session.error().message};
    } else {
      {
        std::lock_guard lock(mutex_);
        session_ = session->get();
      }
      const rig::RunResult result = (*session)->run();
      end = {result.report.outcome, result.run, result.report.message};
      std::lock_guard lock(mutex_);
      session_ = nullptr;
    }
  }
  probe_devices();
  return end;
}

void RigBackend::terminate() {
  std::lock_guard lock(mutex_);
  if (control_) control_->request_terminate();
  if (session_) session_->request_terminate();
}

void RigBackend::abort() {
  std::lock_guard lock(mutex_);
  if (control_) control_->request_abort();
  if (session_) session_->request_abort();
}

}  // namespace ypsrig::station
