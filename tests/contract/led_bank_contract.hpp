// The LedBank contract, as a typed, parameterised GoogleTest suite. Use as
// stage_contract.hpp explains:
//
//   #include "../../contract/led_bank_contract.hpp"
//   INSTANTIATE_TYPED_TEST_SUITE_P(My, LedBankContract, ::testing::Types<MyLedHarness>);
#pragma once

#include <gtest/gtest.h>

#include <concepts>
#include <cstddef>

#include "lifecycle_contract.hpp"
#include "ypsrig/drivers/led_bank.hpp"

namespace ypsrig::drivers::contract {

// Default construction builds the bank UNCONFIGURED with at least 2 LEDs, all off.
template <typename H>
concept LedBankHarness = std::default_initializable<H> && requires(H h) {
  { h.leds() } -> std::same_as<LedBank&>;
  // The device stops answering (true) / answers again; false = cannot (skip).
  { h.inject_timeout(true) } -> std::same_as<bool>;
};

template <typename H>
class LedBankContract : public ::testing::Test {
 protected:
  static_assert(LedBankHarness<H>, "the harness does not model LedBankHarness");
  H h;
  LedBank& leds() { return h.leds(); }
  void bring_up() {
    ASSERT_TRUE(leds().configure());
    ASSERT_TRUE(leds().activate());
  }
  std::vector<bool> states() {
    auto r = leds().read_states();
    EXPECT_TRUE(r) << (r ? "" : r.error().describe());
    return r ? *r : std::vector<bool>{};
  }
  static std::size_t count_on(const std::vector<bool>& s) {
    std::size_t n = 0;
    for (bool b : s) n += b ? 1 : 0;
    return n;
  }
};

TYPED_TEST_SUITE_P(LedBankContract);

TYPED_TEST_P(LedBankContract, DescribesItselfWithoutIo) {
  LedBank& b = this->leds();
  EXPECT_EQ(b.state(), LifecycleState::kUnconfigured);
  ASSERT_GE(b.size(), 2u);
  EXPECT_EQ(b.led_names().size(), b.size());
  EXPECT_FALSE(b.name().empty());
}

TYPED_TEST_P(LedBankContract, EveryCallIsRefusedInTheWrongState) {
  LedBank& b = this->leds();
  for (const auto& r : {b.set_only(0), b.all_off(), b.activate(), b.deactivate()}) {
    ASSERT_FALSE(r) << "succeeded while unconfigured";
    EXPECT_EQ(r.error().code, ErrorCode::kState) << r.error().describe();
  }
  auto rs = b.read_states();
  ASSERT_FALSE(rs);
  EXPECT_EQ(rs.error().code, ErrorCode::kState);
  ASSERT_TRUE(b.configure());
  EXPECT_EQ(this->states().size(), b.size()) << "read-back allowed when configured";
  for (const auto& r : {b.set_only(0), b.all_off()}) {
    ASSERT_FALSE(r) << "switched while only configured";
    EXPECT_EQ(r.error().code, ErrorCode::kState) << r.error().describe();
  }
}

TYPED_TEST_P(LedBankContract, SetOnlyLightsExactlyOne) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  LedBank& b = this->leds();
  for (std::size_t i : {std::size_t{0}, b.size() - 1, b.size() / 2}) {
    ASSERT_TRUE(b.set_only(i)) << i;
    const auto s = this->states();
    ASSERT_EQ(s.size(), b.size());
    EXPECT_TRUE(s[i]) << "LED " << i << " not on";
    EXPECT_EQ(this->count_on(s), 1u) << "after set_only(" << i << ")";
  }
  ASSERT_TRUE(b.all_off());
  EXPECT_EQ(this->count_on(this->states()), 0u);
}

TYPED_TEST_P(LedBankContract, OutOfRangeIndexChangesNothing) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  LedBank& b = this->leds();
  ASSERT_TRUE(b.set_only(1));
  auto r = b.set_only(b.size());
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument) << r.error().describe();
  const auto s = this->states();
  ASSERT_EQ(s.size(), b.size());
  EXPECT_TRUE(s[1]);
  EXPECT_EQ(this->count_on(s), 1u);
}

TYPED_TEST_P(LedBankContract, DeactivateSwitchesEverythingOff) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  LedBank& b = this->leds();
  ASSERT_TRUE(b.set_only(0));
  ASSERT_TRUE(b.deactivate());
  EXPECT_EQ(b.state(), LifecycleState::kConfigured);
  EXPECT_EQ(this->count_on(this->states()), 0u);
  ASSERT_TRUE(b.cleanup());
  EXPECT_EQ(b.state(), LifecycleState::kUnconfigured);
}

TYPED_TEST_P(LedBankContract, TimeoutIsRetryable) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  LedBank& b = this->leds();
  if (!this->h.inject_timeout(true)) GTEST_SKIP() << "cannot inject a timeout";
  auto r = b.set_only(0);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout) << r.error().describe();
  EXPECT_TRUE(r.error().retryable);
  ASSERT_TRUE(this->h.inject_timeout(false));
  EXPECT_TRUE(b.set_only(0)) << "did not recover";
}

TYPED_TEST_P(LedBankContract, LifecycleRefusesCallsInTheWrongState) {
  expect_wrong_state_calls_refused(this->leds());
}

TYPED_TEST_P(LedBankContract, LifecycleFailureRule) {
  expect_failure_rule(this->leds(), [this](bool on) { return this->h.inject_timeout(on); });
}

REGISTER_TYPED_TEST_SUITE_P(LedBankContract, DescribesItselfWithoutIo,
                            EveryCallIsRefusedInTheWrongState, SetOnlyLightsExactlyOne,
                            OutOfRangeIndexChangesNothing, DeactivateSwitchesEverythingOff,
                            TimeoutIsRetryable,
                            LifecycleRefusesCallsInTheWrongState, LifecycleFailureRule);

}  // namespace ypsrig::drivers::contract
