// What the sequencer writes to a real journal besides steps and measurements:
// each step's section and group, and the log records of the run (retries and
// how they ended, a recovered step, prompts and their answers). A scripted
// fake executor (the control flow is under test, not the hardware) on a
// simulated clock.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <deque>
#include <filesystem>
#include <map>

#include "ypsrig/rig/engine/sequencer.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/procedure/loader.hpp"

namespace ypsrig::rig::engine {
namespace {

namespace fs = std::filesystem;

// Returns the scripted values of each step's attempts in order (the last repeats).
class ScriptedExecutor final : public StepExecutor {
 public:
  std::map<std::string, std::deque<std::vector<double>>> values;
  Result<std::vector<double>> execute(StepContext& ctx) override {
    auto& q = values[ctx.step.name];
    if (q.empty()) return std::vector<double>{};
    auto v = q.front();
    if (q.size() > 1) q.pop_front();
    if (auto r = ctx.log(journal::LogLevel::kDebug, "executed"); !r) return fail(r.error());
    return v;
  }
  void safe_state() noexcept override {}
};

class SequencerJournal : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ypsrig-seq-journal-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Runs `body` with a journal; returns the run's log records.
  std::vector<journal::LogRecord> run(const std::string& body, const SequencerOptions& opt = {}) {
    auto j = journal::Journal::open((dir_ / "j.db").string());
    EXPECT_TRUE(j);
    run_ = *j->begin_run({});
    const auto proc =
        procedure::load_procedure_string("procedure: t\nversion: 1\n" + body, "t.yaml");
    drivers::SimClock clock;
    RunControl control;
    Sequencer seq(proc, exec_, clock, control, &*j, run_);
    report_ = seq.run(opt);
    steps_ = *j->steps(run_);
    return *j->logs(run_);
  }
  static bool has(const std::vector<journal::LogRecord>& logs, journal::LogLevel level,
                  const std::string& text) {
    return std::any_of(logs.begin(), logs.end(), [&](const journal::LogRecord& l) {
      return l.level == level && l.message.find(text) != std::string::npos;
    });
  }

  fs::path dir_;
  ScriptedExecutor exec_;
  journal::RunId run_ = 0;
  RunReport report_;
  std::vector<journal::StepRecord> steps_;
};

TEST_F(SequencerJournal, RetriesAndARecoveredStepAreLogged) {
  exec_.values["a"] = {{1}, {5}};
  const auto logs =
      run("main:\n  - check: {name: a, limits: {leds_seen: {min: 3}}}\n"
          "    retry: {limit: 2, delay_s: 1}\n");
  EXPECT_EQ(report_.outcome, Outcome::kPass);
  EXPECT_TRUE(
      has(logs, journal::LogLevel::kWarning, "a (check, attempt 1 of 3): FAIL -- leds_seen = 1"));
  EXPECT_TRUE(has(logs, journal::LogLevel::kWarning, "retrying a in 1 s (attempt 2 of 3)"));
  EXPECT_TRUE(has(logs, journal::LogLevel::kInfo, "a passed on attempt 2 of 3 (recovered)"));
  EXPECT_TRUE(has(logs, journal::LogLevel::kDebug, "executed"))
      << "the executor logs through its StepContext";
  for (const auto& l : logs)
    if (l.message.find("retrying") != std::string::npos) {
      EXPECT_EQ(l.step, "a");
      EXPECT_EQ(l.attempt, 1);
    }
}

TEST_F(SequencerJournal, ExhaustedRetriesAreLogged) {
  exec_.values["a"] = {{1}};
  const auto logs =
      run("main:\n  - check: {name: a, limits: {leds_seen: {min: 3}}}\n"
          "    retry: {limit: 1, on_exhausted: error}\n");
  EXPECT_EQ(report_.outcome, Outcome::kError);
  EXPECT_TRUE(
      has(logs, journal::LogLevel::kWarning, "a: 2 attempts did not pass; on_exhausted: error"));
}

TEST_F(SequencerJournal, PromptsAndTheirAnswersAreLogged) {
  SequencerOptions opt;
  opt.answers = {{"serial", "YPS-000123"}};
  const auto logs =
      run("setup:\n  - prompt: {text: Serial, pattern: '^YPS-[0-9]{6}$', into: serial}\n"
          "  - name: who\n    prompt: {text: Operator}\n"
          "main:\n  - {name: off, leds: off}\n",
          opt);
  EXPECT_EQ(report_.outcome, Outcome::kError) << "no answer for 'who' in batch mode";
  EXPECT_TRUE(has(logs, journal::LogLevel::kInfo, "prompt 'Serial': answer 'YPS-000123'"));
  EXPECT_TRUE(has(logs, journal::LogLevel::kError, "prompt 'Operator': no answer"));
}

TEST_F(SequencerJournal, StepsCarryTheirSectionAndGroup) {
  run("setup:\n  - {name: home, home: all}\n"
      "main:\n  - name: g\n    steps:\n      - check: {name: inner, limits: {leds_seen: {min: "
      "0}}}\n"
      "teardown:\n  - {name: off, leds: off}\n");
  std::map<std::string, std::pair<std::string, std::string>> at;
  for (const auto& s : steps_) at[s.step] = {s.section, s.group};
  EXPECT_EQ(at["home"], (std::pair<std::string, std::string>{"setup", "setup"}));
  EXPECT_EQ(at["g"], (std::pair<std::string, std::string>{"main", "main"}));
  EXPECT_EQ(at["inner"], (std::pair<std::string, std::string>{"main", "main.g"}));
  EXPECT_EQ(at["off"], (std::pair<std::string, std::string>{"teardown", "teardown"}));
}

}  // namespace
}  // namespace ypsrig::rig::engine
