// A scripted RunBackend for the station's tests: a run of a setup step, a
// measure step of `poses` poses (each waits for the test's go-ahead when
// `paced`), an optional prompt, and a teardown step; stop requests end it
// ABORTED (terminate: teardown still runs; abort: it does not). Each run is
// recorded in a real journal (SQLite), so history and artifacts are the
// journal's. Counts run() calls: a refused request must leave it alone.
#pragma once

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <string>

#include "ypsrig/station/backend.hpp"

namespace ypsrig::station::testing {

class FakeBackend final : public RunBackend {
 public:
  explicit FakeBackend(std::string journal_path) : journal_path_(std::move(journal_path)) {}

  int poses = 3;
  bool paced = false;        // each pose waits for release_pose()
  bool with_prompt = false;  // asks "Mount the unit" (OK / Cancel) before measuring
  double failing_value = 0;  // > 0: the measurement is recorded FAIL with this value

  StationInfo info() override {
    StationInfo i;
    i.rig_path = "/rigs/fake.yaml";
    i.rig_sha256 = "00";
    i.rig_name = "fake-rig";
    i.devices = {{"stage", true, "fake"}, {"leds", true, "fake"}, {"ccd", true, "fake"}};
    i.procedures = {{"acceptance", "/procedures/acceptance.yaml", "^YPS-[0-9]{6}$"}};
    return i;
  }

  RunEnd run(const StartRequest& request, RunEvents& events) override {
    ++runs;
    using rig::journal::Outcome;
    auto journal = rig::journal::Journal::open(journal_path_);
    if (!journal) return {Outcome::kError, 0, journal.error().describe()};
    rig::journal::RunIdentity id;
    id.procedure_name = request.procedure;
    id.serial = request.serial;
    id.operator_name = request.operator_name;
    id.station = "ST-test";
    auto run_id = journal->begin_run(id);
    if (!run_id) return {Outcome::kError, 0, run_id.error().describe()};
    events.planned({{"setup", "home"}, {"accuracy", "measure"}, {"teardown", "leds"}}, 3.0, 0.5);
    events.step_began("setup");
    events.step_ended("setup", Outcome::kPass);
    Outcome outcome = Outcome::kPass;
    std::string message;
    if (with_prompt) {
      events.activity("prompt");
      const auto answer = events.ask({"Mount the unit", "", {"OK", "Cancel"}});
      last_answer = answer.value_or("<none>");
      if (!answer || *answer != "OK") outcome = Outcome::kAborted;
    }
    if (outcome == Outcome::kPass) {
      events.step_began("accuracy");
      for (int k = 0; k < poses && !stop_requested(); ++k) {
        events.activity("moving to pose " + std::to_string(k + 1));
        if (paced) wait_for_pose();
        if (stop_requested()) break;
        events.pose_error("accuracy", k, 0.1 * (k + 1), 0.01);
        events.pose_done("accuracy", k + 1, poses, std::nan(""));
      }
      if (stop_requested()) {
        outcome = Outcome::kAborted;
        message = "stopped by the operator";
      } else {
        rig::journal::MeasurementRecord m;
        m.step = "accuracy";
        m.name = "position_error_mm";
        m.unit = "mm";
        m.limits.max = 3.0;
        m.value = failing_value > 0 ? failing_value : 0.3;
        m.outcome = failing_value > 0 ? Outcome::kFail : Outcome::kPass;
        (void)journal->add_measurement(*run_id, m);
        if (failing_value > 0) outcome = Outcome::kFail;
      }
      events.step_ended("accuracy", outcome);
    }
    if (!abort_.load()) {
      events.step_began("teardown");
      teardown_ran = true;
      events.step_ended("teardown", Outcome::kPass);
    }
    (void)journal->finish_run(*run_id, outcome, message);
    terminate_ = abort_ = false;
    return {outcome, *run_id, message};
  }

  void terminate() override {
    terminate_ = true;
    wake();
  }
  void abort() override {
    abort_ = true;
    wake();
  }

  void release_pose() {
    std::lock_guard lock(mutex_);
    ++released_;
    cv_.notify_all();
  }

  std::atomic<int> runs{0};
  std::atomic<bool> teardown_ran{false};
  std::string last_answer;

 private:
  bool stop_requested() const { return terminate_.load() || abort_.load(); }
  void wake() {
    std::lock_guard lock(mutex_);
    cv_.notify_all();
  }
  void wait_for_pose() {
    std::unique_lock lock(mutex_);
    cv_.wait(lock, [&] { return released_ > 0 || stop_requested(); });
    if (released_ > 0) --released_;
  }

  std::string journal_path_;
  std::atomic<bool> terminate_{false}, abort_{false};
  std::mutex mutex_;
  std::condition_variable cv_;
  int released_ = 0;
};

}  // namespace ypsrig::station::testing
