// The sequencer's control flow with a scripted fake executor (a fake is right
// here: these tests are about outcomes, retries, timeouts, teardown and stop
// requests, not about hardware) on a simulated clock.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <deque>
#include <filesystem>
#include <map>
#include <sstream>

#include "ypsrig/rig/engine/sequencer.hpp"
#include "ypsrig/rig/procedure/loader.hpp"

namespace ypsrig::rig::engine {
namespace {

using namespace std::chrono_literals;

// What the fake does on one attempt of a step.
struct Script {
  std::vector<double> values;                // one per declared measurement
  std::optional<Error> error;                // returned instead of values
  Nanoseconds takes{0};                      // simulated time the attempt takes
  std::function<void(RunControl&)> trigger;  // e.g. an operator pressing stop
  bool throws = false;
};

Script v(std::vector<double> values) {
  Script s;
  s.values = std::move(values);
  return s;
}
Script e(Error error) {
  Script s;
  s.error = std::move(error);
  return s;
}

class FakeExecutor final : public StepExecutor {
 public:
  FakeExecutor(drivers::SimClock& clock, RunControl& control) : clock_(clock), control_(control) {}
  // Attempts of `step` take the scripts in order; the last one repeats.
  void script(const std::string& step, std::vector<Script> s) {
    scripts_[step] = {s.begin(), s.end()};
  }

  Result<std::vector<double>> execute(StepContext& ctx) override {
    calls.push_back(ctx.step.name);
    attempts.push_back(ctx.attempt);
    auto it = scripts_.find(ctx.step.name);
    Script s;
    if (it != scripts_.end() && !it->second.empty()) {
      s = it->second.front();
      if (it->second.size() > 1) it->second.pop_front();
    }
    clock_.advance(s.takes);
    if (s.trigger) s.trigger(control_);
    if (s.throws) throw std::runtime_error("driver exploded");
    if (s.error) return fail(*s.error);
    return s.values;
  }
  void safe_state() noexcept override {
    ++safe_states;
    safe_after.push_back(calls.size());
  }

  std::vector<std::string> calls;
  std::vector<int> attempts;
  int safe_states = 0;
  std::vector<std::size_t> safe_after;  // calls.size() at each safe_state()

 private:
  drivers::SimClock& clock_;
  RunControl& control_;
  std::map<std::string, std::deque<Script>> scripts_;
};

procedure::Procedure load(const std::string& body) {
  return procedure::load_procedure_string("procedure: t\nversion: 1\n" + body, "t.yaml");
}

struct Rig {
  drivers::SimClock clock;
  RunControl control;
  FakeExecutor exec{clock, control};
  RunReport run(const procedure::Procedure& p, const SequencerOptions& o = {}) {
    Sequencer seq(p, exec, clock, control);
    return seq.run(o);
  }
};

const char* kThreeSections =
    "setup:\n  - {name: home, home: all}\n"
    "main:\n"
    "  - check: {name: a, limits: {leds_seen: {min: 3}}}\n"
    "  - check: {name: b, limits: {leds_seen: {min: 3, marginal: 1}}}\n"
    "teardown:\n  - {name: off, leds: off}\n";

TEST(Sequencer, AllPassingIsPassWithTeardownAndSafeState) {
  Rig r;
  r.exec.script("a", {v({5})});
  r.exec.script("b", {v({5})});
  const auto rep = r.run(load(kThreeSections));
  EXPECT_EQ(rep.outcome, Outcome::kPass) << rep.message;
  EXPECT_EQ(r.exec.calls, (std::vector<std::string>{"home", "a", "b", "off"}));
  EXPECT_TRUE(rep.teardown_ran);
  EXPECT_EQ(r.exec.safe_states, 1);
  EXPECT_FALSE(rep.marginal());
}

TEST(Sequencer, MarginalPassIsFlagged) {
  Rig r;
  r.exec.script("a", {v({5})});
  r.exec.script("b", {v({3.5})});
  const auto rep = r.run(load(kThreeSections));
  EXPECT_EQ(rep.outcome, Outcome::kPass);
  EXPECT_TRUE(rep.marginal());
  EXPECT_TRUE(rep.steps[2].measurements.at(0).verdict.marginal);
}

TEST(Sequencer, OutOfLimitsIsFailAndMainContinues) {
  Rig r;
  r.exec.script("a", {v({2})});
  r.exec.script("b", {v({5})});
  const auto rep = r.run(load(kThreeSections));
  EXPECT_EQ(rep.outcome, Outcome::kFail);
  EXPECT_EQ(r.exec.calls, (std::vector<std::string>{"home", "a", "b", "off"}));
  EXPECT_NE(rep.message.find("leds_seen = 2"), std::string::npos) << rep.message;
}

TEST(Sequencer, MissingValueFails) {
  Rig r;
  r.exec.script("a", {v({})});
  r.exec.script("b", {v({5})});
  EXPECT_EQ(r.run(load(kThreeSections)).outcome, Outcome::kFail);
}

TEST(Sequencer, ErrorEndsMainButTeardownRuns) {
  Rig r;
  r.exec.script("a", {e(Error{ErrorCode::kDevice, "stage alarm 0x10", false, "stage", "x"})});
  const auto rep = r.run(load(kThreeSections));
  EXPECT_EQ(rep.outcome, Outcome::kError);
  EXPECT_EQ(r.exec.calls, (std::vector<std::string>{"home", "a", "off"}));
  EXPECT_NE(rep.message.find("stage alarm"), std::string::npos) << rep.message;
  EXPECT_EQ(r.exec.safe_states, 1);
}

TEST(Sequencer, FailingSetupSkipsMainNotTeardown) {
  Rig r;
  r.exec.script("home", {e(Error{ErrorCode::kTimeout, "no answer", true, "stage", ""})});
  const auto rep = r.run(load(kThreeSections));
  EXPECT_EQ(rep.outcome, Outcome::kError);
  EXPECT_EQ(r.exec.calls, (std::vector<std::string>{"home", "off"}));
  EXPECT_TRUE(rep.teardown_ran);
}

TEST(Sequencer, ExceptionFromExecutorIsErrorAndEndsSafe) {
  Rig r;
  Script boom;
  boom.throws = true;
  r.exec.script("a", {boom});
  const auto rep = r.run(load(kThreeSections));
  EXPECT_EQ(rep.outcome, Outcome::kError);
  EXPECT_NE(rep.message.find("driver exploded"), std::string::npos) << rep.message;
  EXPECT_EQ(r.exec.calls.back(), "off");
  EXPECT_EQ(r.exec.safe_states, 1);
}

TEST(Sequencer, RetryUntilPassWaitsTheDelayOnTheClock) {
  Rig r;
  r.exec.script("a", {v({1}), v({2}), v({4})});
  const auto p = load(
      "main:\n  - check: {name: a, limits: {leds_seen: {min: 3}}}\n"
      "    retry: {limit: 3, delay_s: 2}\n");
  const auto rep = r.run(p);
  EXPECT_EQ(rep.outcome, Outcome::kPass);
  EXPECT_EQ(rep.steps.at(0).attempts, 3);
  EXPECT_EQ(r.exec.attempts, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(r.clock.now(), Nanoseconds(4s)) << "two delays of 2 s, no delay after the pass";
}

TEST(Sequencer, RetryExhaustedKeepsTheLastOutcome) {
  Rig r;
  r.exec.script("a", {v({1})});
  const auto rep =
      r.run(load("main:\n  - check: {name: a, limits: {leds_seen: {min: 3}}}\n"
                 "    retry: {limit: 2}\n"));
  EXPECT_EQ(rep.outcome, Outcome::kFail);
  EXPECT_EQ(r.exec.calls.size(), 3u);
}

TEST(Sequencer, OnExhaustedErrorAndContinueAndAbort) {
  {
    Rig r;
    r.exec.script("a", {v({1})});
    const auto rep =
        r.run(load("main:\n  - check: {name: a, limits: {leds_seen: {min: 3}}}\n"
                   "    retry: {limit: 1, on_exhausted: error}\n"
                   "  - {name: h, home: all}\n"));
    EXPECT_EQ(rep.outcome, Outcome::kError);
    EXPECT_EQ(r.exec.calls, (std::vector<std::string>{"a", "a"}));
  }
  {
    Rig r;
    r.exec.script("a", {v({1})});
    const auto rep =
        r.run(load("main:\n  - check: {name: a, limits: {leds_seen: {min: 3}}}\n"
                   "    retry: {limit: 1, on_exhausted: continue}\n"
                   "  - {name: h, home: all}\n"));
    EXPECT_EQ(rep.outcome, Outcome::kPass);
    EXPECT_FALSE(rep.steps.at(0).counts);
    EXPECT_EQ(rep.steps.at(0).outcome, Outcome::kFail) << "recorded as it was";
    EXPECT_EQ(r.exec.calls.back(), "h");
  }
  {
    Rig r;
    r.exec.script("a", {v({1})});
    const auto rep =
        r.run(load("main:\n  - check: {name: a, limits: {leds_seen: {min: 3}}}\n"
                   "    retry: {limit: 1, on_exhausted: abort}\n"
                   "  - {name: h, home: all}\n"
                   "teardown:\n  - {name: off, leds: off}\n"));
    EXPECT_EQ(rep.outcome, Outcome::kAborted);
    EXPECT_EQ(r.exec.calls, (std::vector<std::string>{"a", "a", "off"}));
  }
}

TEST(Sequencer, GroupRetryRerunsEveryChild) {
  Rig r;
  r.exec.script("m2", {v({1}), v({5})});
  const auto rep =
      r.run(load("main:\n"
                 "  - name: g\n"
                 "    retry: {limit: 2}\n"
                 "    steps:\n"
                 "      - {name: m1, home: all}\n"
                 "      - check: {name: m2, limits: {leds_seen: {min: 3}}}\n"));
  EXPECT_EQ(rep.outcome, Outcome::kPass);
  EXPECT_EQ(r.exec.calls, (std::vector<std::string>{"m1", "m2", "m1", "m2"}));
  EXPECT_EQ(r.exec.attempts, (std::vector<int>{1, 1, 2, 2})) << "attempts count per step name";
}

TEST(Sequencer, TimeoutIsAnErrorAndIsRetried) {
  Rig r;
  Script slow{{5}, {}, 3s, {}, false};
  Script quick{{5}, {}, 1s, {}, false};
  r.exec.script("a", {slow, quick});
  const auto rep =
      r.run(load("main:\n  - check: {name: a, limits: {leds_seen: {min: 3}}}\n"
                 "    timeout_s: 2\n    retry: {limit: 1}\n"));
  EXPECT_EQ(rep.outcome, Outcome::kPass);
  EXPECT_EQ(rep.steps.at(0).attempts, 2);

  Rig r2;
  r2.exec.script("a", {slow});
  const auto rep2 =
      r2.run(load("main:\n  - check: {name: a, limits: {leds_seen: {min: 3}}}\n"
                  "    timeout_s: 2\n"));
  EXPECT_EQ(rep2.outcome, Outcome::kError);
  EXPECT_NE(rep2.message.find("timeout"), std::string::npos) << rep2.message;
}

TEST(Sequencer, WaitAdvancesTheClock) {
  Rig r;
  const auto rep = r.run(load("main:\n  - wait: 1.5\n"));
  EXPECT_EQ(rep.outcome, Outcome::kPass);
  EXPECT_EQ(r.clock.now(), Nanoseconds(1500ms));
}

TEST(Sequencer, TerminateStopsMainRunsTeardownAndIsAborted) {
  Rig r;
  Script press{{5}, {}, {}, [](RunControl& c) { c.request_terminate(); }, false};
  r.exec.script("a", {press});
  const auto rep = r.run(load(kThreeSections));
  EXPECT_EQ(rep.outcome, Outcome::kAborted);
  EXPECT_EQ(r.exec.calls, (std::vector<std::string>{"home", "a", "off"}));
  EXPECT_TRUE(rep.teardown_ran);
  // Safe at once when "a" stops (before teardown), and again at the end.
  EXPECT_EQ(r.exec.safe_after, (std::vector<std::size_t>{2, 3}));
}

TEST(Sequencer, AbortGoesStraightToTheSafeState) {
  Rig r;
  Script press{{5}, {}, {}, [](RunControl& c) { c.request_abort(); }, false};
  r.exec.script("a", {press});
  const auto rep = r.run(load(kThreeSections));
  EXPECT_EQ(rep.outcome, Outcome::kAborted);
  EXPECT_EQ(r.exec.calls, (std::vector<std::string>{"home", "a"}));
  EXPECT_FALSE(rep.teardown_ran);
  EXPECT_EQ(r.exec.safe_after, (std::vector<std::size_t>{2, 2}));
}

TEST(Sequencer, PromptInBatchModeTakesTheAnswerFromOptions) {
  const auto p = load(
      "setup:\n  - prompt: {text: Serial, pattern: \"^YPS-[0-9]{6}$\", into: serial}\n"
      "main:\n  - {name: h, home: all}\n");
  {
    Rig r;
    SequencerOptions o;
    o.answers["serial"] = "YPS-000042";
    const auto rep = r.run(p, o);
    EXPECT_EQ(rep.outcome, Outcome::kPass);
    EXPECT_EQ(rep.fields.at("serial"), "YPS-000042");
  }
  {
    Rig r;
    SequencerOptions o;
    o.answers["serial"] = "YPS-42";
    const auto rep = r.run(p, o);
    EXPECT_EQ(rep.outcome, Outcome::kFail);
    EXPECT_TRUE(r.exec.calls.empty()) << "a failed setup skips main";
  }
  {
    Rig r;
    const auto rep = r.run(p);
    EXPECT_EQ(rep.outcome, Outcome::kError);
    EXPECT_NE(rep.message.find("--answer serial="), std::string::npos) << rep.message;
  }
  {
    Rig r;
    SequencerOptions o;
    o.batch = false;
    std::istringstream in("YPS-123456\n");
    std::ostringstream out;
    o.in = &in;
    o.out = &out;
    EXPECT_EQ(r.run(p, o).outcome, Outcome::kPass);
    EXPECT_EQ(out.str(), "Serial: ");
  }
}

TEST(Sequencer, JournalGetsEveryAttemptAndMeasurement) {
  const auto db =
      std::filesystem::temp_directory_path() / ("ypsrig-seq-" + std::to_string(::getpid()) + ".db");
  std::filesystem::remove(db);
  auto j = journal::Journal::open(db.string());
  ASSERT_TRUE(j);
  const auto run = *j->begin_run({});
  Rig r;
  r.exec.script("a", {v({1}), v({4})});
  const auto p = load(
      "main:\n  - check: {name: a, limits: {leds_seen: {min: 3}}}\n"
      "    retry: {limit: 1}\n");
  Sequencer seq(p, r.exec, r.clock, r.control, &*j, run);
  const auto rep = seq.run();
  EXPECT_EQ(rep.outcome, Outcome::kPass) << rep.message;
  const auto steps = *j->steps(run);
  ASSERT_EQ(steps.size(), 2u);
  EXPECT_EQ(steps[0].outcome, Outcome::kFail);
  EXPECT_EQ(steps[1].outcome, Outcome::kPass);
  EXPECT_EQ(steps[1].attempt, 2);
  const auto ms = *j->measurements(run);
  ASSERT_EQ(ms.size(), 2u);
  EXPECT_EQ(ms[0].value, 1);
  EXPECT_EQ(ms[0].outcome, Outcome::kFail);
  EXPECT_EQ(ms[1].limits.min, 3);
  std::filesystem::remove(db);
  std::filesystem::remove(db.string() + "-wal");
  std::filesystem::remove(db.string() + "-shm");
}

}  // namespace
}  // namespace ypsrig::rig::engine
