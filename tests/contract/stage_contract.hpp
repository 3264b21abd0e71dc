// The Stage contract: what every Stage implementation must do, as a typed,
// parameterised GoogleTest suite. An implementation's test file provides a
// harness (the StageHarness concept below), includes this header in exactly
// ONE .cpp of its test binary, and instantiates:
//
//   #include "../../contract/stage_contract.hpp"   // path relative to the test
//   using StageImpls = ::testing::Types<MyStageHarness>;
//   INSTANTIATE_TYPED_TEST_SUITE_P(My, StageContract, StageImpls);
//
// The harness builds the device in a known state and can make it fault. A
// fault the implementation cannot produce returns false and that test is
// skipped (reported as skipped, never passed).
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <concepts>
#include <cstdint>

#include "lifecycle_contract.hpp"
#include "ypsrig/drivers/stage.hpp"

namespace ypsrig::drivers::contract {

// What a Stage harness provides. Construction (default) builds the device,
// UNCONFIGURED, with whatever stands behind it (a simulated world, a server
// on loopback) and no faults; the stage powers up unhomed.
template <typename H>
concept StageHarness = std::default_initializable<H> &&
    requires(H h, AxisKind a, std::uint32_t code) {
  { h.stage() } -> std::same_as<Stage&>;
  { h.clock() } -> std::same_as<Clock&>;  // the clock the device waits on
  // Generous bound for one home or one move of the test (device clock time).
  { h.move_timeout() } -> std::convertible_to<Nanoseconds>;
  // |actual - target| after settling, per axis (mm or rad).
  { h.position_tolerance(a) } -> std::convertible_to<double>;
  // A target inside the soft limits, at least ~10 tolerances from home on every axis.
  { h.reachable_target() } -> std::convertible_to<StagePose>;
  // Faults; false = this implementation cannot produce it (the test skips).
  { h.inject_alarm(a, code) } -> std::same_as<bool>;  // the axis raises alarm `code`
  { h.inject_stall(a) } -> std::same_as<bool>;        // the axis stops following its profile
  {
    h.inject_timeout(true)
    } -> std::same_as<bool>;  // the device stops answering (true) / answers again
  {h.clear_faults()};         // the causes go away (alarms stay latched)
};

template <typename H>
class StageContract : public ::testing::Test {
 protected:
  static_assert(StageHarness<H>, "the harness does not model StageHarness");
  H h;

  Stage& stage() { return h.stage(); }
  // Configured, activated and homed; fails the test otherwise.
  void bring_up() {
    ASSERT_TRUE(stage().configure()) << "configure";
    ASSERT_TRUE(stage().activate()) << "activate";
    ASSERT_TRUE(stage().home()) << "home";
    auto st = wait_until_settled(stage(), h.clock(), h.move_timeout());
    ASSERT_TRUE(st) << st.error().describe();
    ASSERT_TRUE(st->homed());
  }
  StageStatus poll_ok() {
    auto st = stage().poll();
    EXPECT_TRUE(st) << (st ? "" : st.error().describe());
    return st ? *st : StageStatus{};
  }
  // An axis of the stage, the first one (every stage has at least one).
  AxisKind first_axis() { return stage().axes().front(); }
};

TYPED_TEST_SUITE_P(StageContract);

TYPED_TEST_P(StageContract, DescribesItselfWithoutIo) {
  Stage& s = this->stage();
  EXPECT_EQ(s.state(), LifecycleState::kUnconfigured);
  ASSERT_GE(s.axes().size(), 1u);
  ASSERT_LE(s.axes().size(), 6u);
  for (std::size_t i = 1; i < s.axes().size(); ++i)
    EXPECT_LT(index_of(s.axes()[i - 1]), index_of(s.axes()[i])) << "axes in kinematic order";
  for (AxisKind a : s.axes()) EXPECT_TRUE(s.soft_limits().range[a].has_value()) << to_string(a);
  EXPECT_FALSE(s.name().empty());
}

TYPED_TEST_P(StageContract, EveryVerbIsRefusedBeforeConfigure) {
  Stage& s = this->stage();
  const auto expect_state = [](const auto& r, const char* what) {
    ASSERT_FALSE(r) << what << " succeeded while unconfigured";
    EXPECT_EQ(r.error().code, ErrorCode::kState) << what << ": " << r.error().describe();
  };
  expect_state(s.poll(), "poll");
  expect_state(s.home(), "home");
  expect_state(s.move_to(this->h.reachable_target()), "move_to");
  expect_state(s.stop(), "stop");
  expect_state(s.quick_stop(), "quick_stop");
  expect_state(s.reset_alarm(), "reset_alarm");
  expect_state(s.activate(), "activate");
  expect_state(s.deactivate(), "deactivate");
  EXPECT_EQ(s.state(), LifecycleState::kUnconfigured);
}

TYPED_TEST_P(StageContract, ConfiguredIsReadOnly) {
  Stage& s = this->stage();
  ASSERT_TRUE(s.configure());
  EXPECT_EQ(s.state(), LifecycleState::kConfigured);
  const StageStatus st = this->poll_ok();
  EXPECT_EQ(st.axes.size(), s.axes().size());
  auto again = s.configure();
  ASSERT_FALSE(again) << "configure twice";
  EXPECT_EQ(again.error().code, ErrorCode::kState);
  for (const auto& r : {s.home(), s.move_to(this->h.reachable_target()), s.stop()}) {
    ASSERT_FALSE(r) << "a command succeeded while only configured";
    EXPECT_EQ(r.error().code, ErrorCode::kState) << r.error().describe();
  }
  EXPECT_TRUE(s.quick_stop()) << "quick_stop is the safety path, allowed when configured";
  ASSERT_TRUE(s.cleanup());
  EXPECT_EQ(s.state(), LifecycleState::kUnconfigured);
}

TYPED_TEST_P(StageContract, MoveBeforeHomingIsRefused) {
  Stage& s = this->stage();
  ASSERT_TRUE(s.configure());
  ASSERT_TRUE(s.activate());
  const StageStatus st = this->poll_ok();
  if (st.homed()) GTEST_SKIP() << "this stage powers up homed";
  auto r = s.move_to(this->h.reachable_target());
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kState) << r.error().describe();
}

TYPED_TEST_P(StageContract, HomesAndMovesToTarget) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  Stage& s = this->stage();
  const StagePose target = this->h.reachable_target();
  ASSERT_TRUE(s.move_to(target));
  auto st = wait_until_settled(s, this->h.clock(), this->h.move_timeout());
  ASSERT_TRUE(st) << st.error().describe();
  EXPECT_EQ(st->motion, MotionState::kIdle);
  for (AxisKind a : s.axes())
    EXPECT_NEAR(st->actual[a], target[a], this->h.position_tolerance(a)) << to_string(a);
  for (const AxisStatus& ax : st->axes) {
    EXPECT_TRUE(ax.in_position) << to_string(ax.axis);
    EXPECT_FALSE(ax.moving) << to_string(ax.axis);
    EXPECT_EQ(ax.position, st->actual[ax.axis]) << "per-axis and pose views agree";
  }
}

TYPED_TEST_P(StageContract, SoftLimitsAreCheckedBeforeAnyMotion) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  Stage& s = this->stage();
  const StageStatus before = this->poll_ok();
  for (AxisKind a : s.axes()) {
    const AxisRange range = *s.soft_limits().range[a];
    for (double outside : {range.max + 1e-3 * (range.max - range.min) + 1e-6,
                           range.min - 1e-3 * (range.max - range.min) - 1e-6}) {
      StagePose target = this->h.reachable_target();
      target[a] = outside;
      auto r = s.move_to(target);
      ASSERT_FALSE(r) << to_string(a) << " = " << outside << " was accepted";
      EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument) << r.error().describe();
    }
  }
  const StageStatus after = this->poll_ok();
  EXPECT_EQ(after.motion, MotionState::kIdle) << "a refused move started motion";
  for (AxisKind a : s.axes())
    EXPECT_NEAR(after.actual[a], before.actual[a], this->h.position_tolerance(a));
}

TYPED_TEST_P(StageContract, RefusesAxesItDoesNotHaveAndNonFiniteTargets) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  Stage& s = this->stage();
  for (AxisKind a : kAllAxes) {
    bool present = false;
    for (AxisKind b : s.axes()) present = present || a == b;
    StagePose target = this->h.reachable_target();
    if (present) {
      target[a] = std::nan("");
    } else {
      target[a] = is_prismatic(a) ? 1.0 : 0.01;
    }
    auto r = s.move_to(target);
    ASSERT_FALSE(r) << to_string(a) << (present ? " = nan" : " (absent) accepted");
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument) << r.error().describe();
  }
}

TYPED_TEST_P(StageContract, MoveWhileBusyIsRefused) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  Stage& s = this->stage();
  ASSERT_TRUE(s.move_to(this->h.reachable_target()));
  auto again = s.move_to(this->h.reachable_target());
  ASSERT_FALSE(again) << "a second move was accepted while the first one runs";
  EXPECT_EQ(again.error().code, ErrorCode::kState) << again.error().describe();
  auto home = s.home();
  ASSERT_FALSE(home) << "homing was accepted while a move runs";
  EXPECT_EQ(home.error().code, ErrorCode::kState) << home.error().describe();
  EXPECT_TRUE(wait_until_settled(s, this->h.clock(), this->h.move_timeout()));
}

TYPED_TEST_P(StageContract, StopEndsAMoveEarly) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  Stage& s = this->stage();
  const StagePose target = this->h.reachable_target();
  ASSERT_TRUE(s.move_to(target));
  auto moving = s.poll();
  ASSERT_TRUE(moving);
  EXPECT_NE(moving->motion, MotionState::kIdle) << "a move that just started reports motion";
  ASSERT_TRUE(s.stop());
  auto st = wait_until_settled(s, this->h.clock(), this->h.move_timeout());
  ASSERT_TRUE(st) << st.error().describe();
  double max_remaining = 0;
  for (AxisKind a : s.axes())
    max_remaining = std::max(max_remaining,
                             std::abs(st->actual[a] - target[a]) / this->h.position_tolerance(a));
  EXPECT_GT(max_remaining, 1.0) << "stopped at once, yet reached the target";
}

TYPED_TEST_P(StageContract, QuickStopHaltsMotion) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  Stage& s = this->stage();
  ASSERT_TRUE(s.move_to(this->h.reachable_target()));
  ASSERT_TRUE(s.quick_stop());
  auto st = wait_until_settled(s, this->h.clock(), this->h.move_timeout());
  ASSERT_TRUE(st) << st.error().describe();
  for (const AxisStatus& ax : st->axes) EXPECT_FALSE(ax.moving) << to_string(ax.axis);
  // The stage stays usable after a quick stop.
  ASSERT_TRUE(s.move_to(this->h.reachable_target()));
  EXPECT_TRUE(wait_until_settled(s, this->h.clock(), this->h.move_timeout()));
}

TYPED_TEST_P(StageContract, AlarmIsReportedWithItsCodeAndBlocksMotion) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  Stage& s = this->stage();
  const AxisKind axis = this->first_axis();
  constexpr std::uint32_t kCode = 0x30;  // arbitrary, non-zero
  if (!this->h.inject_alarm(axis, kCode)) GTEST_SKIP() << "cannot inject an alarm";
  const StageStatus st = this->poll_ok();
  EXPECT_EQ(st.motion, MotionState::kAlarm);
  ASSERT_TRUE(st.alarm().has_value());
  EXPECT_EQ(st.alarm()->axis, axis);
  EXPECT_EQ(st.alarm()->code, kCode);
  auto r = s.move_to(this->h.reachable_target());
  ASSERT_FALSE(r) << "moved with an alarm active";
  EXPECT_EQ(r.error().code, ErrorCode::kDevice) << r.error().describe();
  this->h.clear_faults();
  ASSERT_TRUE(s.reset_alarm());
  EXPECT_FALSE(this->poll_ok().alarm().has_value()) << "alarm still active after reset";
  ASSERT_TRUE(s.move_to(this->h.reachable_target()));
  EXPECT_TRUE(wait_until_settled(s, this->h.clock(), this->h.move_timeout()));
}

TYPED_TEST_P(StageContract, StalledAxisNeverReportsSettledAtTarget) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  Stage& s = this->stage();
  const AxisKind axis = this->first_axis();
  if (!this->h.inject_stall(axis)) GTEST_SKIP() << "cannot inject a stall";
  const StagePose target = this->h.reachable_target();
  ASSERT_TRUE(s.move_to(target));
  auto st = wait_until_settled(s, this->h.clock(), this->h.move_timeout());
  ASSERT_FALSE(st) << "a stalled axis reported settled at " << st->actual[axis];
  EXPECT_TRUE(st.error().code == ErrorCode::kDevice || st.error().code == ErrorCode::kTimeout)
      << st.error().describe();
}

TYPED_TEST_P(StageContract, TimeoutIsRetryable) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  Stage& s = this->stage();
  if (!this->h.inject_timeout(true)) GTEST_SKIP() << "cannot inject a timeout";
  auto r = s.poll();
  ASSERT_FALSE(r) << "answered while not answering";
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout) << r.error().describe();
  EXPECT_TRUE(r.error().retryable);
  ASSERT_TRUE(this->h.inject_timeout(false));
  EXPECT_TRUE(s.poll()) << "did not recover once the device answered again";
}

TYPED_TEST_P(StageContract, DeactivateStopsAndDisablesCommands) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  Stage& s = this->stage();
  ASSERT_TRUE(s.move_to(this->h.reachable_target()));
  ASSERT_TRUE(s.deactivate());
  EXPECT_EQ(s.state(), LifecycleState::kConfigured);
  auto r = s.move_to(this->h.reachable_target());
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kState);
  auto st = wait_until_settled(s, this->h.clock(), this->h.move_timeout());
  ASSERT_TRUE(st) << "deactivate must leave the stage stopped: " << st.error().describe();
  auto c = s.cleanup();
  EXPECT_TRUE(c) << c.error().describe();
  EXPECT_EQ(s.state(), LifecycleState::kUnconfigured);
}

TYPED_TEST_P(StageContract, LifecycleRefusesCallsInTheWrongState) {
  expect_wrong_state_calls_refused(this->stage());
}

TYPED_TEST_P(StageContract, LifecycleFailureRule) {
  expect_failure_rule(this->stage(), [this](bool on) { return this->h.inject_timeout(on); });
}

REGISTER_TYPED_TEST_SUITE_P(StageContract, DescribesItselfWithoutIo,
                            EveryVerbIsRefusedBeforeConfigure, ConfiguredIsReadOnly,
                            MoveBeforeHomingIsRefused, HomesAndMovesToTarget,
                            SoftLimitsAreCheckedBeforeAnyMotion,
                            RefusesAxesItDoesNotHaveAndNonFiniteTargets, MoveWhileBusyIsRefused,
                            StopEndsAMoveEarly, QuickStopHaltsMotion,
                            AlarmIsReportedWithItsCodeAndBlocksMotion,
                            StalledAxisNeverReportsSettledAtTarget, TimeoutIsRetryable,
                            DeactivateStopsAndDisablesCommands,
                            LifecycleRefusesCallsInTheWrongState, LifecycleFailureRule);

}  // namespace ypsrig::drivers::contract
