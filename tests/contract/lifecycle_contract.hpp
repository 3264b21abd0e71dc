// The Device lifecycle contract (device.hpp), shared by the Stage, LedBank
// and LinearCcdArray suites: each calls these checks from its own typed tests
// with its harness's fault injection.
//
// - expect_wrong_state_calls_refused: every transition called in a state that
//   does not allow it returns kState and leaves the state as it was.
// - expect_failure_rule: with the device made to fail (`fault(true)`), a
//   failed configure() leaves kUnconfigured, a failed activate() kConfigured,
//   a failed deactivate() still ends kConfigured. A transition the fault does
//   not make fail (it does no I/O the fault reaches) must then succeed as
//   usual; when no transition fails at all the test is skipped, never passed.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "ypsrig/drivers/device.hpp"

namespace ypsrig::drivers::contract {

inline void expect_refused(const Result<void>& r, Device& d, LifecycleState before,
                           const char* what) {
  ASSERT_FALSE(r) << what << " succeeded in state " << to_string(before);
  EXPECT_EQ(r.error().code, ErrorCode::kState) << what << ": " << r.error().describe();
  EXPECT_EQ(d.state(), before) << what << " refused, yet the state changed";
}

inline void expect_wrong_state_calls_refused(Device& d) {
  using S = LifecycleState;
  ASSERT_EQ(d.state(), S::kUnconfigured);
  expect_refused(d.activate(), d, S::kUnconfigured, "activate");
  expect_refused(d.deactivate(), d, S::kUnconfigured, "deactivate");
  expect_refused(d.cleanup(), d, S::kUnconfigured, "cleanup");
  ASSERT_TRUE(d.configure());
  expect_refused(d.configure(), d, S::kConfigured, "configure");
  expect_refused(d.deactivate(), d, S::kConfigured, "deactivate");
  ASSERT_TRUE(d.activate());
  expect_refused(d.configure(), d, S::kActive, "configure");
  expect_refused(d.activate(), d, S::kActive, "activate");
  expect_refused(d.cleanup(), d, S::kActive, "cleanup (deactivate first)");
  ASSERT_TRUE(d.deactivate());
  ASSERT_TRUE(d.cleanup());
  EXPECT_EQ(d.state(), S::kUnconfigured);
}

// `fault(bool)` starts / ends the failure and returns false when the harness
// cannot produce it (then the test skips). `end_fault_clears` is false for a
// fault that cannot be undone (a USB unplug): only deactivate() is tried.
template <typename Fault>
void expect_failure_rule(Device& d, Fault&& fault, bool end_fault_clears = true) {
  using S = LifecycleState;
  int failed = 0;
  std::string which;
  const auto note = [&](const Result<void>& r, const char* call, S expected) {
    if (r) return false;
    ++failed;
    which += std::string(" ") + call;
    EXPECT_EQ(d.state(), expected) << "failed " << call << ": " << r.error().describe();
    return true;
  };
  if (end_fault_clears) {
    if (!fault(true)) GTEST_SKIP() << "cannot make the device fail";
    const auto c = d.configure();
    ASSERT_TRUE(fault(false));
    if (!note(c, "configure", S::kUnconfigured)) {
      EXPECT_EQ(d.state(), S::kConfigured);
    }
    if (d.state() == S::kUnconfigured) {
      ASSERT_TRUE(d.configure());
    }

    ASSERT_TRUE(fault(true));
    const auto a = d.activate();
    ASSERT_TRUE(fault(false));
    if (!note(a, "activate", S::kConfigured)) {
      EXPECT_EQ(d.state(), S::kActive);
    }
    if (d.state() == S::kConfigured) {
      ASSERT_TRUE(d.activate());
    }
  } else {
    ASSERT_TRUE(d.configure());
    ASSERT_TRUE(d.activate());
  }

  if (!fault(true)) GTEST_SKIP() << "cannot make the device fail";
  const auto x = d.deactivate();
  if (end_fault_clears) {
    ASSERT_TRUE(fault(false));
  }
  if (!note(x, "deactivate", S::kConfigured)) {
    EXPECT_EQ(d.state(), S::kConfigured);
  }
  if (!x) expect_refused(d.deactivate(), d, S::kConfigured, "deactivate after a failed one");
  EXPECT_TRUE(d.cleanup()) << "cleanup after the failure rule";
  EXPECT_EQ(d.state(), S::kUnconfigured);
  if (failed == 0) GTEST_SKIP() << "the injected fault makes no transition fail";
  ::testing::Test::RecordProperty("failed_transitions", which);
}

}  // namespace ypsrig::drivers::contract
