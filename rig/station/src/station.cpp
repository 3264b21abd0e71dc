#include "ypsrig/station/station.hpp"

#include <openssl/rand.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <stdexcept>

#include <fmt/format.h>

#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/reports/writers.hpp"
#include "ypsrig/rig/operator_text.hpp"
#include "ypsrig/rig/report_loader.hpp"

namespace ypsrig::station {

namespace {

using json = nlohmann::json;
using rig::journal::Outcome;
using Steady = std::chrono::steady_clock;

std::string random_hex(std::size_t bytes) {
  std::vector<unsigned char> b(bytes);
  if (RAND_bytes(b.data(), static_cast<int>(b.size())) != 1)
    throw std::runtime_error("station: no random bytes for the CSRF token (OpenSSL RAND_bytes)");
  std::string s;
  for (unsigned char c : b) s += fmt::format("{:02x}", c);
  return s;
}

std::string lower(const char* s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

json number_or_null(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

CommandResult refuse(int status, const std::string& message, const std::string& field = "") {
  json body = {{"error", message}};
  if (!field.empty()) body["field"] = field;
  return {status, body};
}

// A string field of a command's body: "" when absent, nullopt when present
// but not a string.
std::optional<std::string> text_field(const json& body, const char* key) {
  if (!body.is_object() || !body.contains(key)) return std::string();
  if (!body[key].is_string()) return std::nullopt;
  return body[key].get<std::string>();
}

// "<= 3", ">= 1", "== 2 ± 0.1", "[1, 3]": the limit a failing measurement broke.
std::string limit_text(const rig::journal::Limits& l) {
  if (l.equals) return fmt::format("== {} ± {}", *l.equals, l.tolerance);
  if (l.min && l.max) return fmt::format("[{}, {}]", *l.min, *l.max);
  if (l.max) return fmt::format("<= {}", *l.max);
  if (l.min) return fmt::format(">= {}", *l.min);
  return "-";
}

}  // namespace

// The run on screen (the current or the last one). Namespace scope, not
// nested in State: clang 14 cannot use a nested class's member initialisers
// inside its enclosing class (std::optional<Run> there).
namespace {
struct Step {
  std::string name, kind, state = "pending";
};
struct ErrorPoint {
  std::string step;
  std::int64_t pose;
  double position_mm, rotation_deg;
};
struct RunView {
  StartRequest request;
  std::string started_utc, state = "running";
  std::vector<Step> steps;
  int current_step = -1;
  std::int64_t pose_k = 0, pose_n = 0;
  double eta_s = std::nan("");
  Steady::time_point step_started{};
  std::string activity = "idle";
  std::vector<ErrorPoint> errors;
  double position_limit_mm = std::nan(""), rotation_limit_deg = std::nan("");
  std::optional<PromptQuestion> prompt;
  std::string prompt_id;
  std::optional<std::string> prompt_answer;
};
}  // namespace

struct Station::State {
  using Run = RunView;
  std::uint64_t seq = 0;
  std::uint64_t prompts = 0;  // prompt ids are p1, p2, ... over the station's life
  bool busy = false;
  bool stop_requested = false;
  std::optional<Run> run;
  json verdict;  // null until the first run ends
  json history = json::array();
};

// The backend's events, applied to the state under the station's lock.
class Station::Events final : public RunEvents {
 public:
  explicit Events(Station& s) : s_(s) {}

  void planned(const std::vector<PlannedStep>& steps, double position_limit_mm,
               double rotation_limit_deg) override {
    update([&](RunView& r) {
      r.steps.clear();
      for (const auto& p : steps) r.steps.push_back({p.name, p.kind});
      r.position_limit_mm = position_limit_mm;
      r.rotation_limit_deg = rotation_limit_deg;
    });
  }
  void step_began(const std::string& step) override {
    update([&](RunView& r) {
      const auto i = find(r, step);
      if (i < 0) r.steps.push_back({step, ""});
      r.current_step = i < 0 ? static_cast<int>(r.steps.size()) - 1 : i;
      auto& s = r.steps[static_cast<std::size_t>(r.current_step)];
      s.state = "running";
      // The progress bar follows the steps that move through poses; a
      // teardown keeps the last one's on screen.
      if (s.kind == "measure" || s.kind == "register" || s.kind == "calibrate" ||
          s.kind == "check") {
        r.pose_k = r.pose_n = 0;
        r.eta_s = std::nan("");
      }
      r.step_started = Steady::now();
    });
  }
  void step_ended(const std::string& step, Outcome outcome) override {
    update([&](RunView& r) {
      if (const auto i = find(r, step); i >= 0)
        r.steps[static_cast<std::size_t>(i)].state = lower(to_string(outcome));
    });
  }
  void pose_done(const std::string&, std::int64_t done, std::int64_t total, double eta_s) override {
    update([&](RunView& r) {
      r.pose_k = done;
      r.pose_n = total;
      // Without the run API's estimate: this step's rest at its pace so far.
      const double elapsed = std::chrono::duration<double>(Steady::now() - r.step_started).count();
      r.eta_s = std::isfinite(eta_s) ? eta_s
                : done > 0 ? elapsed / static_cast<double>(done) * static_cast<double>(total - done)
                           : std::nan("");
    });
  }
  void pose_error(const std::string& step, std::int64_t pose, double position_mm,
                  double rotation_deg) override {
    update([&](RunView& r) {
      if (r.errors.size() >= s_.options_.max_error_points) r.errors.erase(r.errors.begin());
      r.errors.push_back({step, pose, position_mm, rotation_deg});
    });
  }
  void activity(const std::string& what) override {
    update([&](RunView& r) { r.activity = what; });
  }
  std::optional<std::string> ask(const PromptQuestion& q) override {
    std::unique_lock lock(s_.mutex_);
    auto& r = *s_.state_->run;
    r.prompt = q;
    r.prompt_id = "p" + std::to_string(++s_.state_->prompts);
    r.prompt_answer.reset();
    const std::string before = r.activity;
    r.activity = "prompt";
    ++s_.state_->seq;
    lock.unlock();
    s_.changed();
    lock.lock();
    s_.cv_.wait(lock, [&] { return r.prompt_answer || s_.state_->stop_requested; });
    auto answer = r.prompt_answer;
    r.prompt.reset();
    r.prompt_answer.reset();
    r.activity = before;
    ++s_.state_->seq;
    lock.unlock();
    s_.changed();
    return answer;
  }

 private:
  static int find(const RunView& r, const std::string& step) {
    for (std::size_t i = 0; i < r.steps.size(); ++i)
      if (r.steps[i].name == step) return static_cast<int>(i);
    return -1;
  }
  template <typename F>
  void update(F&& f) {
    {
      std::lock_guard lock(s_.mutex_);
      f(*s_.state_->run);
      ++s_.state_->seq;
    }
    s_.changed();
  }
  Station& s_;
};

Station::Station(RunBackend& backend, StationOptions options)
    : backend_(backend),
      options_(std::move(options)),
      csrf_(random_hex(16)),
      state_(std::make_unique<State>()) {
  refresh_history();
}

Station::~Station() {
  {
    std::lock_guard lock(mutex_);
    if (state_->busy) {
      state_->stop_requested = true;
      backend_.terminate();
    }
  }
  cv_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void Station::set_change_hook(std::function<void()> hook) {
  std::lock_guard lock(mutex_);
  hook_ = std::move(hook);
}

void Station::changed() {
  std::function<void()> hook;
  {
    std::lock_guard lock(mutex_);
    hook = hook_;
  }
  if (hook) hook();
}

std::uint64_t Station::seq() const {
  std::lock_guard lock(mutex_);
  return state_->seq;
}

json Station::state() const {
  const StationInfo info = backend_.info();
  json doc;
  doc["station"] = options_.station_id;
  doc["version"] = options_.version;
  doc["rig"] = {{"path", info.rig_path}, {"sha256", info.rig_sha256}, {"name", info.rig_name}};
  if (info.calibration_path) {
    json cal = {{"path", *info.calibration_path},
                {"sha256", info.calibration_sha256.value_or("")},
                {"created_utc", info.calibration_created_utc.value_or("")},
                {"age_days", nullptr}};
    if (const auto created = parse_iso_utc(info.calibration_created_utc.value_or(""))) {
      const auto now = std::chrono::duration_cast<std::chrono::milliseconds>(
                           std::chrono::system_clock::now().time_since_epoch())
                           .count();
      cal["age_days"] = static_cast<double>(now - *created) / 86'400'000.0;
    }
    doc["calibration"] = cal;
  } else {
    doc["calibration"] = nullptr;
  }
  doc["devices"] = json::array();
  for (const auto& d : info.devices)
    doc["devices"].push_back(
        {{"name", d.name}, {"state", d.up ? "up" : "down"}, {"detail", d.detail}});
  doc["procedures"] = json::array();
  for (const auto& p : info.procedures)
    doc["procedures"].push_back(
        {{"name", p.name},
         {"path", p.path},
         {"serial_pattern", p.serial_pattern.empty() ? json(nullptr) : json(p.serial_pattern)}});
  doc["auth_required"] = options_.auth_required;
  doc["csrf"] = csrf_;

  std::lock_guard lock(mutex_);
  doc["seq"] = state_->seq;
  doc["busy"] = state_->busy;
  if (const auto& r = state_->run) {
    json run = {{"serial", r->request.serial},
                {"operator", r->request.operator_name},
                {"procedure", r->request.procedure},
                {"started_utc", r->started_utc},
                {"state", r->state},
                {"current_step", r->current_step},
                {"pose", {{"k", r->pose_k}, {"n", r->pose_n}}},
                {"eta_s", number_or_null(r->eta_s)},
                {"activity", r->activity}};
    run["steps"] = json::array();
    for (const auto& s : r->steps)
      run["steps"].push_back({{"name", s.name}, {"kind", s.kind}, {"state", s.state}});
    run["errors"] = json::array();
    for (const auto& e : r->errors)
      run["errors"].push_back({{"step", e.step},
                               {"pose", e.pose},
                               {"position_mm", number_or_null(e.position_mm)},
                               {"rotation_deg", number_or_null(e.rotation_deg)}});
    run["limits"] = std::isfinite(r->position_limit_mm) || std::isfinite(r->rotation_limit_deg)
                        ? json{{"position_mm", number_or_null(r->position_limit_mm)},
                               {"rotation_deg", number_or_null(r->rotation_limit_deg)}}
                        : json(nullptr);
    run["prompt"] = r->prompt
                        ? json{{"id", r->prompt_id},
                               {"text", r->prompt->text},
                               {"pattern", r->prompt->pattern.empty() ? json(nullptr)
                                                                      : json(r->prompt->pattern)},
                               {"choices", r->prompt->choices}}
                        : json(nullptr);
    doc["run"] = run;
  } else {
    doc["run"] = nullptr;
  }
  doc["verdict"] = state_->verdict;
  doc["history"] = state_->history;
  return doc;
}

CommandResult Station::start(const json& body) {
  const auto serial = text_field(body, "serial");
  const auto operator_name = text_field(body, "operator");
  const auto procedure = text_field(body, "procedure");
  if (!body.is_object()) return refuse(400, "the body must be a JSON object");
  if (!serial) return refuse(400, "serial must be a string", "serial");
  if (!operator_name) return refuse(400, "operator must be a string", "operator");
  if (!procedure) return refuse(400, "procedure must be a string", "procedure");

  const StationInfo info = backend_.info();
  const ProcedureInfo* proc = nullptr;
  for (const auto& p : info.procedures)
    if (p.name == *procedure || (procedure->empty() && info.procedures.size() == 1)) proc = &p;
  if (!proc)
    return refuse(400,
                  procedure->empty() ? "procedure is required (this station offers several)"
                                     : "procedure '" + rig::printable(*procedure) +
                                           "' is not one this station offers",
                  "procedure");
  if (serial->empty()) return refuse(400, "serial is required", "serial");
  if (auto why = rig::answer_problem(*serial, proc->serial_pattern))
    return refuse(400, "serial '" + rig::printable(*serial) + "' " + *why, "serial");
  if (operator_name->empty()) return refuse(400, "operator is required", "operator");
  if (auto why = rig::operator_text_problem(*operator_name))
    return refuse(400, "operator: " + *why, "operator");

  StartRequest request{*serial, *operator_name, proc->name};
  std::thread finished;
  {
    std::lock_guard lock(mutex_);
    if (state_->busy)
      return refuse(409, "a run is in progress: " + rig::printable(state_->run->request.serial));
    state_->busy = true;
    state_->stop_requested = false;
    state_->verdict = nullptr;
    state_->run.emplace();
    state_->run->request = request;
    state_->run->started_utc = utc_now();
    ++state_->seq;
    // The previous run's thread has set busy = false and at most finishes its
    // last notifications, which take mutex_: join it outside the lock (joining
    // here deadlocked a start that came as the last run ended).
    finished = std::move(worker_);
  }
  if (finished.joinable()) finished.join();
  // Only here after busy was false: no other start() touches worker_ now.
  worker_ = std::thread([this, request] { worker(request); });
  changed();
  return {202, {{"ok", true}}};
}

void Station::worker(StartRequest request) {
  Events events(*this);
  RunEnd end;
  try {
    end = backend_.run(request, events);
  } catch (const std::exception& e) {  // a backend must not throw; the station stays up
    end = {Outcome::kError, 0, e.what()};
  }
  json verdict = {{"outcome", to_string(end.outcome)},
                  {"serial", request.serial},
                  {"run_id", end.run_id == 0 ? json(nullptr) : json(end.run_id)},
                  {"message", end.message},
                  {"failing", json::array()}};
  if (end.run_id > 0 && !options_.journal_path.empty()) {
    if (auto j = rig::journal::Journal::open_read_only(options_.journal_path)) {
      if (auto ms = j->measurements(end.run_id)) {
        // The last attempt of each measurement decides.
        std::map<std::pair<std::string, std::string>, rig::journal::MeasurementRecord> last;
        for (const auto& m : *ms) last[{m.step, m.name}] = m;
        for (const auto& [key, m] : last)
          if (m.outcome == Outcome::kFail)
            verdict["failing"].push_back({{"step", m.step},
                                          {"measurement", m.name},
                                          {"value", number_or_null(m.value)},
                                          {"unit", m.unit},
                                          {"limit", limit_text(m.limits)}});
      }
    }
  }
  refresh_history();
  {
    std::lock_guard lock(mutex_);
    state_->verdict = verdict;
    state_->run->state = "finished";
    state_->run->activity = "idle";
    state_->run->prompt.reset();
    state_->busy = false;
    ++state_->seq;
  }
  cv_.notify_all();
  changed();
  if (options_.on_run_end) options_.on_run_end();
}

CommandResult Station::stop() {
  {
    std::lock_guard lock(mutex_);
    if (!state_->busy) return refuse(409, "no run is in progress");
    state_->stop_requested = true;
    state_->run->state = "stopping";
    ++state_->seq;
    backend_.terminate();
  }
  cv_.notify_all();
  changed();
  return {202, {{"ok", true}}};
}

CommandResult Station::abort(const json& body) {
  if (!body.is_object() || !body.contains("confirm") || body["confirm"] != true)
    return refuse(400, "abort needs {\"confirm\": true}", "confirm");
  {
    std::lock_guard lock(mutex_);
    if (!state_->busy) return refuse(409, "no run is in progress");
    state_->stop_requested = true;
    state_->run->state = "stopping";
    ++state_->seq;
    backend_.abort();
  }
  cv_.notify_all();
  changed();
  return {202, {{"ok", true}}};
}

CommandResult Station::answer(const json& body) {
  const auto id = text_field(body, "id");
  const auto answer = text_field(body, "answer");
  if (!body.is_object() || !id || !answer)
    return refuse(400, "the body must be {\"id\": string, \"answer\": string}");
  {
    std::lock_guard lock(mutex_);
    auto& run = state_->run;
    if (!state_->busy || !run || !run->prompt || run->prompt_id != *id || run->prompt_answer)
      return refuse(409, "prompt '" + rig::printable(*id) + "' is not open");
    const auto& q = *run->prompt;
    if (!q.choices.empty() &&
        std::find(q.choices.begin(), q.choices.end(), *answer) == q.choices.end())
      return refuse(400, "answer '" + rig::printable(*answer) + "' is not one of the choices",
                    "answer");
    if (auto why = rig::answer_problem(*answer, q.pattern))
      return refuse(400, "answer '" + rig::printable(*answer) + "' " + *why, "answer");
    run->prompt_answer = *answer;
  }
  cv_.notify_all();
  return {200, {{"ok", true}}};
}

void Station::wait_idle() {
  std::unique_lock lock(mutex_);
  cv_.wait(lock, [&] { return !state_->busy; });
}

void Station::refresh_history() {
  json history = json::array();
  if (!options_.journal_path.empty()) {
    if (auto j = rig::journal::Journal::open_read_only(options_.journal_path)) {
      if (auto runs = j->runs()) {
        for (auto it = runs->rbegin(); it != runs->rend() && history.size() < options_.history_size;
             ++it) {
          const std::string base = "/artifacts/" + std::to_string(it->id) + "/";
          history.push_back({{"run_id", it->id},
                             {"serial", it->identity.serial},
                             {"procedure", it->identity.procedure_name},
                             {"outcome", to_string(it->outcome)},
                             {"started_utc", it->identity.started_utc},
                             {"operator", it->identity.operator_name},
                             {"links",
                              {{"html", base + "report.html"},
                               {"json", base + "record.json"},
                               {"junit", base + "junit.xml"},
                               {"certificate", base + "certificate.pdf"}}}});
        }
      }
    }
  }
  std::lock_guard lock(mutex_);
  state_->history = std::move(history);
}

std::optional<Artifact> Station::artifact(std::int64_t run, std::string_view name) const {
  using Writer = std::string (*)(const reports::Record&);
  static const std::map<std::string_view, std::pair<const char*, Writer>> kKinds = {
      {"report.html", {"text/html; charset=utf-8", &reports::to_html}},
      {"record.json", {"application/json", &reports::to_json}},
      {"junit.xml", {"application/xml", &reports::to_junit}},
      {"certificate.pdf", {"application/pdf", &reports::to_certificate_pdf}},
  };
  const auto kind = kKinds.find(name);
  if (kind == kKinds.end() || run <= 0 || options_.journal_path.empty()) return std::nullopt;
  auto j = rig::journal::Journal::open_read_only(options_.journal_path);
  if (!j) return std::nullopt;
  // Only this journal's runs, and only finished ones (a record is final).
  auto summary = j->run(run);
  if (!summary || summary->outcome == Outcome::kRunning) return std::nullopt;
  auto record = rig::load_record(*j, run, {.with_files = false});
  if (!record) return std::nullopt;
  return Artifact{kind->second.first, kind->second.second(*record)};
}

}  // namespace ypsrig::station
