// rig::RunSession on the in-process simulated rig (fixtures/rigs/sim.yaml):
// the devices end deactivated, LEDs off and the stage at rest on every exit
// path (PASS, FAIL, ERROR, an exception, a stop from another thread); the
// observer sees the run in order; the Operator answers prompts and is
// cancelled by a stop.
#include <gtest/gtest.h>

#include <unistd.h>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "support/cli_fixture.hpp"
#include "ypsrig/rig/session/run_session.hpp"

namespace ypsrig::rig {
namespace {

namespace fs = std::filesystem;
using engine::Outcome;

const std::string kSource = YPSRIG_SOURCE_DIR;
const std::string kSimRig = kSource + "/fixtures/rigs/sim.yaml";
// Every step kind, PASSes on sim.yaml with its calibration (~0.4 s of CPU).
const std::string kTrial = kSource + "/tests/unit/engine/crash-trial.yaml";
const std::string kTrialCalibration = kSource + "/tests/unit/engine/crash-trial-calibration.yaml";

// A sim stage decelerates in well under this after its quick stop.
constexpr auto kStageRestTime = std::chrono::seconds(10);

// Records every event, as one line each, in order.
class EventLog final : public RunObserver {
 public:
  void run_started(const RunStarted& e) override {
    started = e;
    lines.push_back("started " + e.identity.serial);
  }
  void step_begins(const StepBegins& e) override { lines.push_back("begin " + e.step); }
  void step_ends(const engine::StepReport& r) override {
    lines.push_back("end " + r.step + " " + to_string(r.outcome));
  }
  void pose_committed(const PoseCommitted& e) override {
    poses.push_back(e.pose);
    lines.push_back("pose " + e.pose.step + " " + std::to_string(e.pose.done) + "/" +
                    std::to_string(e.pose.total));
    if (on_pose) on_pose(e);
  }
  void activity(const ActivityEvent& e) override { activities.push_back(e); }
  void run_finished(const RunFinished& e) override {
    finished = e;
    lines.push_back(std::string("finished ") + to_string(e.outcome));
  }
  std::vector<std::string> lines;
  std::vector<engine::PoseProgress> poses;
  std::vector<ActivityEvent> activities;
  std::optional<RunStarted> started;
  std::optional<RunFinished> finished;
  std::function<void(const PoseCommitted&)> on_pose;
};

// Blocks the run thread in an event until another thread has made its request.
struct Handshake {
  std::mutex m;
  std::condition_variable cv;
  bool reached = false, requested = false;
  void reach_and_wait() {
    std::unique_lock lock(m);
    reached = true;
    cv.notify_all();
    cv.wait(lock, [&] { return requested; });
  }
  void wait_reached() {
    std::unique_lock lock(m);
    cv.wait(lock, [&] { return reached; });
  }
  void done() {
    std::lock_guard lock(m);
    requested = true;
    cv.notify_all();
  }
};

class RunSessionTest : public ypsrig::testing::CliFixture {
 protected:
  RunRequest request(const std::string& procedure) const {
    RunRequest r;
    r.procedure = procedure;
    r.rig = kSimRig;
    r.calibration = kTrialCalibration;
    r.out = path("out");
    r.batch = true;
    r.durability = journal::Durability::kProcessCrash;
    return r;
  }
  std::string file(const std::string& name, const std::string& text) const {
    write(name, text);
    return path(name);
  }
  std::unique_ptr<RunSession> open(const RunRequest& r, const RunHooks& hooks = {}) {
    auto s = RunSession::open(r, hooks);
    EXPECT_TRUE(s) << s.error().describe();
    return s ? std::move(*s) : nullptr;
  }

  // The safe state at the hardware's side after a run: every device
  // deactivated, every LED off, the stage at rest once it has decelerated.
  static void expect_safe(const RunSession& s) {
    const RigDevices& d = s.devices();
    for (const drivers::Device* dev : {static_cast<const drivers::Device*>(d.stage.get()),
                                       static_cast<const drivers::Device*>(d.leds.get()),
                                       static_cast<const drivers::Device*>(d.ccd.get())})
      EXPECT_NE(dev->state(), drivers::LifecycleState::kActive) << dev->name();
    for (bool on : d.world->led_states()) EXPECT_FALSE(on);
    d.clock->sleep_for(kStageRestTime);
    EXPECT_EQ(d.world->stage_status().motion, drivers::MotionState::kIdle);
  }
  static Outcome journaled(RunSession& s) {
    auto runs = s.journal().runs();
    EXPECT_TRUE(runs);
    for (const auto& r : *runs)
      if (r.id == s.run_id()) return r.outcome;
    return Outcome::kRunning;
  }

  // Runs kTrial; when pose `pose` of registration is committed, another
  // thread makes `request` while the run thread waits for it.
  RunResult stopped_at_pose(std::int64_t pose, const std::function<void(RunSession&)>& request_stop,
                            EventLog& log, std::unique_ptr<RunSession>& s);
};

TEST_F(RunSessionTest, APassingRunIsRecordedAndEndsWithTheDevicesDeactivated) {
  auto r = request(kTrial);
  r.answers["operator"] = "Ann Example";
  auto s = open(r);
  ASSERT_TRUE(s);
  const auto res = s->run();
  EXPECT_EQ(res.report.outcome, Outcome::kPass) << res.report.message;
  EXPECT_TRUE(res.brought_up);
  EXPECT_TRUE(res.record_problem.empty()) << res.record_problem;
  EXPECT_TRUE(fs::exists(res.record_path));
  ASSERT_TRUE(res.record);
  EXPECT_EQ(res.record->metadata.at("operator"), "Ann Example");
  EXPECT_EQ(s->identity().operator_name, "Ann Example");
  EXPECT_EQ(journaled(*s), Outcome::kPass);
  expect_safe(*s);
}

TEST_F(RunSessionTest, AFailingRunEndsSafeAndNamesTheFailingMeasurement) {
  const auto proc = file("fail.yaml",
                         "procedure: tight\nversion: 1\nsetup:\n  - home: all\nmain:\n"
                         "  - measure:\n      name: accuracy\n"
                         "      poses: {list: [[0, 0, 60, 0], [20, 10, 80, 15]]}\n"
                         "      limits:\n        position_error_mm: {max: 0.000001}\n");
  EventLog log;
  auto s = open(request(proc), {nullptr, &log, nullptr, {}});
  ASSERT_TRUE(s);
  const auto res = s->run();
  EXPECT_EQ(res.report.outcome, Outcome::kFail);
  ASSERT_TRUE(log.finished);
  ASSERT_EQ(log.finished->failed.size(), 1u);
  EXPECT_EQ(log.finished->failed[0].step, "accuracy");
  EXPECT_EQ(log.finished->failed[0].name, "position_error_mm");
  EXPECT_NE(log.finished->failed[0].limit.find("1e-06"), std::string::npos)
      << log.finished->failed[0].limit;
  ASSERT_TRUE(log.started);
  EXPECT_EQ(log.started->position_limit_mm, 0.000001);
  EXPECT_EQ(journaled(*s), Outcome::kFail);
  expect_safe(*s);
}

TEST_F(RunSessionTest, AStepErrorEndsSafe) {
  // A home cannot finish in 1 ms of station time: ERROR "timeout".
  const auto proc =
      file("error.yaml",
           "procedure: slow\nversion: 1\nsetup:\n  - home: all\n    timeout_s: 0.001\n"
           "main:\n  - measure: {poses: {list: [[0, 0, 60, 0]]}}\n");
  auto s = open(request(proc));
  ASSERT_TRUE(s);
  const auto res = s->run();
  EXPECT_EQ(res.report.outcome, Outcome::kError) << res.report.message;
  EXPECT_EQ(journaled(*s), Outcome::kError);
  expect_safe(*s);
}

TEST_F(RunSessionTest, AnExceptionBeforeTheFirstStepIsRecordedError) {
  struct Throwing final : RunObserver {
    void run_started(const RunStarted&) override { throw std::runtime_error("display broke"); }
    void run_finished(const RunFinished& e) override { finished = e; }
    std::optional<RunFinished> finished;
  } obs;
  auto s = open(request(kTrial), {nullptr, &obs, nullptr, {}});
  ASSERT_TRUE(s);
  const auto res = s->run();
  EXPECT_EQ(res.report.outcome, Outcome::kError);
  EXPECT_NE(res.report.message.find("display broke"), std::string::npos) << res.report.message;
  EXPECT_EQ(journaled(*s), Outcome::kError);
  ASSERT_TRUE(obs.finished) << "run_finished follows run_started on every path";
  EXPECT_EQ(obs.finished->outcome, Outcome::kError);
  EXPECT_TRUE(fs::exists(res.record_path)) << "the record is closed and written";
  expect_safe(*s);
}

TEST_F(RunSessionTest, AnExceptionThroughTheSequencerMidRunIsRecordedErrorAndEndsSafe) {
  // Not a std::exception: the sequencer does not catch it, so it leaves the
  // run mid-step (LEDs flashing, the stage homed) through RunSession::run's
  // own scope, where only the ActiveRig brings the rig to its safe state.
  struct Throwing final : RunObserver {
    void activity(const ActivityEvent& e) override {
      if (e.kind == engine::ActivityKind::kFlashing && e.step == "registration") throw 42;
    }
  } obs;
  auto s = open(request(kTrial), {nullptr, &obs, nullptr, {}});
  ASSERT_TRUE(s);
  const auto res = s->run();
  EXPECT_EQ(res.report.outcome, Outcome::kError);
  EXPECT_NE(res.report.message.find("unexpected error"), std::string::npos) << res.report.message;
  EXPECT_EQ(journaled(*s), Outcome::kError);
  EXPECT_TRUE(fs::exists(res.record_path)) << "the record is closed and written";
  expect_safe(*s);
}

RunResult RunSessionTest::stopped_at_pose(std::int64_t pose,
                                          const std::function<void(RunSession&)>& request_stop,
                                          EventLog& log, std::unique_ptr<RunSession>& s) {
  Handshake h;
  log.on_pose = [&](const PoseCommitted& e) {
    if (e.pose.step == "registration" && e.pose.done == pose) h.reach_and_wait();
  };
  s = open(request(kTrial), {nullptr, &log, nullptr, {}});
  if (!s) return {};
  std::thread stopper([&] {
    h.wait_reached();
    request_stop(*s);
    h.done();
  });
  auto res = s->run();
  stopper.join();
  return res;
}

TEST_F(RunSessionTest, TerminateFromAnotherThreadEndsAbortedWithTeardownAndTheRigSafe) {
  EventLog log;
  std::unique_ptr<RunSession> s;
  const auto res = stopped_at_pose(
      2, [](RunSession& r) { r.request_terminate(); }, log, s);
  ASSERT_TRUE(s);
  EXPECT_EQ(res.report.outcome, Outcome::kAborted);
  EXPECT_TRUE(res.report.teardown_ran);
  EXPECT_NE(std::find(log.lines.begin(), log.lines.end(), "end park PASS"), log.lines.end())
      << "teardown's home ran";
  EXPECT_EQ(log.poses.back().done, 2) << "no pose after the stop";
  EXPECT_EQ(journaled(*s), Outcome::kAborted);
  expect_safe(*s);
}

TEST_F(RunSessionTest, AbortFromAnotherThreadSkipsTeardownAndLeavesTheRigSafe) {
  EventLog log;
  std::unique_ptr<RunSession> s;
  const auto res = stopped_at_pose(
      1, [](RunSession& r) { r.request_abort(); }, log, s);
  ASSERT_TRUE(s);
  EXPECT_EQ(res.report.outcome, Outcome::kAborted);
  EXPECT_FALSE(res.report.teardown_ran);
  EXPECT_EQ(std::find(log.lines.begin(), log.lines.end(), "begin park"), log.lines.end())
      << "no teardown step began";
  EXPECT_EQ(journaled(*s), Outcome::kAborted);
  expect_safe(*s);
}

TEST_F(RunSessionTest, TheObserverSeesStepsAndPosesInOrder) {
  EventLog log;
  auto r = request(kTrial);
  r.answers["serial"] = "YPS-000042";
  auto s = open(r, {nullptr, &log, nullptr, {}});
  ASSERT_TRUE(s);
  const auto res = s->run();
  ASSERT_EQ(res.report.outcome, Outcome::kPass) << res.report.message;
  ASSERT_FALSE(log.lines.empty());
  EXPECT_EQ(log.lines.front(), "started YPS-000042");
  EXPECT_EQ(log.lines.back(), "finished PASS");
  // Steps in procedure order, each begun before it ends, its poses between.
  std::vector<std::string> ends;
  for (const auto& l : log.lines)
    if (l.rfind("end ", 0) == 0) ends.push_back(l);
  EXPECT_EQ(ends,
            (std::vector<std::string>{
                "end home PASS", "end setup-check PASS", "end registration PASS", "end settle PASS",
                "end accuracy PASS", "end teardown-check PASS", "end park PASS"}));
  const auto at = [&](const std::string& line) {
    return std::find(log.lines.begin(), log.lines.end(), line) - log.lines.begin();
  };
  EXPECT_LT(at("begin accuracy"), at("pose accuracy 1/4"));
  EXPECT_LT(at("pose accuracy 1/4"), at("pose accuracy 4/4"));
  EXPECT_LT(at("pose accuracy 4/4"), at("end accuracy PASS"));
  // Poses counted 1..n per step; measure poses carry their errors.
  ASSERT_TRUE(log.started);
  const auto planned = std::find_if(log.started->steps.begin(), log.started->steps.end(),
                                    [](const PlannedStep& p) { return p.name == "accuracy"; });
  ASSERT_NE(planned, log.started->steps.end());
  EXPECT_EQ(planned->poses, 4);
  std::int64_t last = 0;
  for (const auto& p : log.poses) {
    if (p.step != "accuracy") continue;
    EXPECT_EQ(p.done, ++last);
    EXPECT_EQ(p.total, 4);
    ASSERT_TRUE(p.position_error_mm);
    EXPECT_LT(*p.position_error_mm, 3.0) << "the procedure's limit, and it passed";
  }
  EXPECT_EQ(last, 4);
  // Activities: moving and flashing LEDs with their names, within a pose.
  const auto flashing =
      std::find_if(log.activities.begin(), log.activities.end(), [](const ActivityEvent& a) {
        return a.kind == engine::ActivityKind::kFlashing && a.step == "accuracy";
      });
  ASSERT_NE(flashing, log.activities.end());
  EXPECT_FALSE(flashing->led_name.empty());
  EXPECT_EQ(flashing->pose, 1);
  EXPECT_EQ(flashing->poses, 4);
  EXPECT_TRUE(std::any_of(log.activities.begin(), log.activities.end(),
                          [](const auto& a) { return a.kind == engine::ActivityKind::kMoving; }));
}

// Answers from a list; counts the questions; blocks when told to, until cancelled.
class ScriptedOperator final : public Operator {
 public:
  std::optional<std::string> ask(const OperatorPrompt& p, const Refused&) override {
    std::unique_lock lock(m_);
    asked.push_back(p);
    if (block) {
      blocked = true;
      cv_.notify_all();
      cv_.wait(lock, [&] { return cancelled_; });
    }
    if (cancelled_ || answers.empty()) return std::nullopt;
    auto a = answers.front();
    answers.erase(answers.begin());
    return a;
  }
  void cancel() override {
    std::lock_guard lock(m_);
    cancelled_ = true;
    cv_.notify_all();
  }
  void wait_blocked() {
    std::unique_lock lock(m_);
    cv_.wait(lock, [&] { return blocked; });
  }
  std::vector<std::string> answers;
  std::vector<OperatorPrompt> asked;
  bool block = false, blocked = false;

 private:
  std::mutex m_;
  std::condition_variable cv_;
  bool cancelled_ = false;
};

const char* const kPromptProcedure =
    "procedure: prompts\nversion: 1\nsetup:\n"
    "  - prompt: {text: \"Serial?\", pattern: \"^YPS-[0-9]{6}$\", into: serial}\n"
    "  - home: all\n"
    "main:\n"
    "  - prompt: {text: \"Cable colour?\", pattern: \"^(red|blue)$\", into: cable}\n"
    "  - measure: {poses: {list: [[0, 0, 60, 0]]}}\n";

TEST_F(RunSessionTest, TheOperatorAnswersTheIdentityPromptAtOpenAndTheOthersInTheRun) {
  ScriptedOperator op;
  op.answers = {"YPS-123456", "blue"};
  auto r = request(file("prompts.yaml", kPromptProcedure));
  r.batch = false;
  auto s = open(r, {&op, nullptr, nullptr, {}});
  ASSERT_TRUE(s);
  ASSERT_EQ(op.asked.size(), 1u) << "only the identity prompt before the run is recorded";
  EXPECT_EQ(op.asked[0].key, "serial");
  EXPECT_EQ(s->identity().serial, "YPS-123456");
  const auto res = s->run();
  EXPECT_EQ(res.report.outcome, Outcome::kPass) << res.report.message;
  ASSERT_EQ(op.asked.size(), 2u);
  EXPECT_EQ(op.asked[1].text, "Cable colour?");
  EXPECT_EQ(op.asked[1].pattern, "^(red|blue)$");
  EXPECT_EQ(res.report.fields.at("cable"), "blue");
}

TEST_F(RunSessionTest, AStopCancelsAPromptInProgress) {
  ScriptedOperator op;
  op.answers = {"YPS-123456"};
  auto r = request(file("prompts.yaml", kPromptProcedure));
  r.batch = false;
  EventLog log;
  auto s = open(r, {&op, &log, nullptr, {}});
  ASSERT_TRUE(s);
  op.block = true;  // the run's prompt waits for an answer that never comes
  std::thread stopper([&] {
    op.wait_blocked();
    s->request_terminate();
  });
  const auto res = s->run();
  stopper.join();
  EXPECT_EQ(res.report.outcome, Outcome::kAborted) << res.report.message;
  EXPECT_TRUE(std::any_of(log.activities.begin(), log.activities.end(), [](const auto& a) {
    return a.kind == engine::ActivityKind::kPrompt && a.text == "Cable colour?";
  }));
  expect_safe(*s);
}

TEST_F(RunSessionTest, BadInputIsRefusedBeforeAnythingIsCreated) {
  auto r = request(file("prompts.yaml", kPromptProcedure));
  r.answers["serial"] = "YPS-12";  // the pattern wants six digits
  auto s = RunSession::open(r);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(s.error().message.find("does not match ^YPS-[0-9]{6}$"), std::string::npos)
      << s.error().message;
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}

TEST_F(RunSessionTest, ASessionNeverRunIsRecordedAborted) {
  std::string db;
  {
    auto s = open(request(kTrial));
    ASSERT_TRUE(s);
    db = s->journal_path();
  }
  auto j = journal::Journal::open_read_only(db);
  ASSERT_TRUE(j);
  auto runs = j->runs();
  ASSERT_TRUE(runs);
  ASSERT_EQ(runs->size(), 1u);
  EXPECT_EQ(runs->front().outcome, Outcome::kAborted);
  EXPECT_EQ(runs->front().message, "closed before it ran");
}

}  // namespace
}  // namespace ypsrig::rig
