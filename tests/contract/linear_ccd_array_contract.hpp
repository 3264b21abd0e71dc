// The LinearCcdArray contract, as a typed, parameterised GoogleTest suite.
// Use as stage_contract.hpp explains:
//
//   #include "../../contract/linear_ccd_array_contract.hpp"
//   INSTANTIATE_TYPED_TEST_SUITE_P(My, LinearCcdArrayContract, ::testing::Types<MyCcdHarness>);
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <concepts>
#include <cstdint>

#include "lifecycle_contract.hpp"
#include "ypsrig/drivers/linear_ccd_array.hpp"

namespace ypsrig::drivers::contract {

// Default construction builds the board UNCONFIGURED, looking at a dark scene.
template <typename H>
concept LinearCcdArrayHarness = std::default_initializable<H> && requires(H h, bool b) {
  { h.ccd() } -> std::same_as<LinearCcdArray&>;
  { h.clock() } -> std::same_as<Clock&>;  // the clock the device stamps and waits on
  { h.capture_timeout() } -> std::convertible_to<Nanoseconds>;
  // Put a bright point source in view of every unit (true) or none (false);
  // false = the harness cannot (the test skips).
  { h.illuminate(b) } -> std::same_as<bool>;
  // The next line set is lost in transport; false = cannot (skip).
  { h.inject_dropped_frame() } -> std::same_as<bool>;
  // The board stops answering (true) / answers again; false = cannot (skip).
  { h.inject_timeout(b) } -> std::same_as<bool>;
  // Optional: `bool unplug()`, the board disconnects for good (LifecycleFailureRule).
};

template <typename H>
class LinearCcdArrayContract : public ::testing::Test {
 protected:
  static_assert(LinearCcdArrayHarness<H>, "the harness does not model LinearCcdArrayHarness");
  H h;
  LinearCcdArray& ccd() { return h.ccd(); }
  void bring_up() {
    ASSERT_TRUE(ccd().configure());
    ASSERT_TRUE(ccd().activate());
  }
  LineSet capture_ok() {
    auto r = ccd().capture(h.capture_timeout());
    EXPECT_TRUE(r) << (r ? "" : r.error().describe());
    return r ? *r : LineSet{};
  }
  // Mean of (dark reference - signal) over the effective pixels of a line: > 0 with light.
  double mean_light(const std::vector<std::uint16_t>& line) {
    const auto& g = ccd().geometry();
    double dark = 0;
    for (int e = g.shielded_first; e <= g.shielded_last; ++e) dark += line[e];
    dark /= g.shielded_last - g.shielded_first + 1;
    double sum = 0;
    for (int j = 0; j < g.effective_pixels; ++j) sum += dark - line[g.leading_elements + j];
    return sum / g.effective_pixels;
  }
  double max_light(const std::vector<std::uint16_t>& line) {
    const auto& g = ccd().geometry();
    double dark = 0;
    for (int e = g.shielded_first; e <= g.shielded_last; ++e) dark += line[e];
    dark /= g.shielded_last - g.shielded_first + 1;
    double m = -1e300;
    for (int j = 0; j < g.effective_pixels; ++j)
      m = std::max(m, dark - line[g.leading_elements + j]);
    return m;
  }
};

TYPED_TEST_SUITE_P(LinearCcdArrayContract);

TYPED_TEST_P(LinearCcdArrayContract, DescribesItselfWithoutIo) {
  LinearCcdArray& c = this->ccd();
  EXPECT_EQ(c.state(), LifecycleState::kUnconfigured);
  EXPECT_GE(c.unit_count(), 3u);
  const auto& g = c.geometry();
  EXPECT_GE(g.raw_elements, g.leading_elements + g.effective_pixels);
  EXPECT_LT(c.integration_limits().min, c.integration_limits().max);
  EXPECT_GT(c.full_scale(), 0);
  EXPECT_FALSE(c.name().empty());
}

TYPED_TEST_P(LinearCcdArrayContract, EveryCallIsRefusedInTheWrongState) {
  LinearCcdArray& c = this->ccd();
  auto cap = c.capture(this->h.capture_timeout());
  ASSERT_FALSE(cap);
  EXPECT_EQ(cap.error().code, ErrorCode::kState);
  auto it = c.set_integration_time(std::chrono::milliseconds(1));
  ASSERT_FALSE(it);
  EXPECT_EQ(it.error().code, ErrorCode::kState);
  ASSERT_FALSE(c.activate());
  ASSERT_TRUE(c.configure());
  EXPECT_TRUE(c.set_integration_time(std::chrono::milliseconds(1))) << "allowed when configured";
  cap = c.capture(this->h.capture_timeout());
  ASSERT_FALSE(cap) << "captured while only configured";
  EXPECT_EQ(cap.error().code, ErrorCode::kState);
}

TYPED_TEST_P(LinearCcdArrayContract, CapturesOneLinePerUnitWithTheRawLayout) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  LinearCcdArray& c = this->ccd();
  const LineSet s = this->capture_ok();
  ASSERT_EQ(s.lines.size(), c.unit_count());
  for (const auto& line : s.lines) {
    ASSERT_EQ(line.size(), static_cast<std::size_t>(c.geometry().raw_elements));
    for (std::uint16_t v : line) ASSERT_LE(v, c.full_scale());
  }
  EXPECT_EQ(s.integration, c.integration_time());
}

TYPED_TEST_P(LinearCcdArrayContract, SequenceAndTimestampsAdvance) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  LinearCcdArray& c = this->ccd();
  const auto integration = std::chrono::milliseconds(2);
  ASSERT_TRUE(c.set_integration_time(integration));
  const Nanoseconds before = this->h.clock().now();
  const LineSet a = this->capture_ok();
  const LineSet b = this->capture_ok();
  EXPECT_EQ(b.sequence, a.sequence + 1);
  EXPECT_GE(a.timestamp - before, integration) << "integration started after the call";
  EXPECT_GE(b.timestamp - a.timestamp, integration);
  EXPECT_LE(b.timestamp, this->h.clock().now());
  EXPECT_EQ(a.integration, integration);
}

TYPED_TEST_P(LinearCcdArrayContract, IntegrationTimeOutsideLimitsIsRefused) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  LinearCcdArray& c = this->ccd();
  ASSERT_TRUE(c.set_integration_time(std::chrono::milliseconds(3)));
  const auto lim = c.integration_limits();
  for (Microseconds bad : {lim.min - Microseconds(1), lim.max + Microseconds(1), Microseconds(0)}) {
    auto r = c.set_integration_time(bad);
    ASSERT_FALSE(r) << bad.count() << " us accepted";
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument) << r.error().describe();
  }
  EXPECT_EQ(c.integration_time(), std::chrono::milliseconds(3))
      << "a refused value changed the setting";
}

TYPED_TEST_P(LinearCcdArrayContract, LightLowersTheRawSignal) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  if (!this->h.illuminate(false)) GTEST_SKIP() << "cannot control the scene";
  const LineSet dark = this->capture_ok();
  ASSERT_TRUE(this->h.illuminate(true));
  const LineSet lit = this->capture_ok();
  ASSERT_EQ(dark.lines.size(), lit.lines.size());
  for (std::size_t u = 0; u < lit.lines.size(); ++u) {
    // The line image is a peak: its maximum stands well above the dark line's.
    EXPECT_GT(this->max_light(lit.lines[u]), this->max_light(dark.lines[u]) + 100)
        << "unit " << u << ": no line image (raw counts fall with light)";
  }
}

TYPED_TEST_P(LinearCcdArrayContract, DroppedFrameShowsAsASequenceGap) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  const LineSet a = this->capture_ok();
  if (!this->h.inject_dropped_frame()) GTEST_SKIP() << "cannot drop a frame";
  const LineSet b = this->capture_ok();
  EXPECT_GT(b.sequence, a.sequence + 1) << "the loss is invisible";
  EXPECT_TRUE(b.has(kLineSetSequenceGap) || b.has(kLineSetOverrun));
}

TYPED_TEST_P(LinearCcdArrayContract, TimeoutIsRetryable) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  LinearCcdArray& c = this->ccd();
  if (!this->h.inject_timeout(true)) GTEST_SKIP() << "cannot inject a timeout";
  auto r = c.capture(this->h.capture_timeout());
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout) << r.error().describe();
  EXPECT_TRUE(r.error().retryable);
  ASSERT_TRUE(this->h.inject_timeout(false));
  EXPECT_TRUE(c.capture(this->h.capture_timeout())) << "did not recover";
}

TYPED_TEST_P(LinearCcdArrayContract, DeactivateStopsCapture) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  LinearCcdArray& c = this->ccd();
  ASSERT_TRUE(c.deactivate());
  auto r = c.capture(this->h.capture_timeout());
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kState);
  ASSERT_TRUE(c.cleanup());
  EXPECT_EQ(c.state(), LifecycleState::kUnconfigured);
}

TYPED_TEST_P(LinearCcdArrayContract, SplitCaptureIsRefusedOutOfOrder) {
  LinearCcdArray& c = this->ccd();
  auto b = c.begin_capture(this->h.capture_timeout());
  ASSERT_FALSE(b) << "begun while unconfigured";
  EXPECT_EQ(b.error().code, ErrorCode::kState);
  EXPECT_FALSE(c.capture_begun());
  this->bring_up();
  if (this->HasFatalFailure()) return;
  auto f = c.finish_capture();
  ASSERT_FALSE(f) << "finished what was never begun";
  EXPECT_EQ(f.error().code, ErrorCode::kState);
  ASSERT_TRUE(c.begin_capture(this->h.capture_timeout()));
  EXPECT_TRUE(c.capture_begun());
  b = c.begin_capture(this->h.capture_timeout());
  ASSERT_FALSE(b) << "two captures begun at once";
  EXPECT_EQ(b.error().code, ErrorCode::kState);
  auto cap = c.capture(this->h.capture_timeout());
  ASSERT_FALSE(cap) << "a whole capture inside a begun one";
  EXPECT_EQ(cap.error().code, ErrorCode::kState);
  EXPECT_TRUE(c.finish_capture()) << "the refused calls spoiled the capture begun";
  EXPECT_FALSE(c.capture_begun());
  EXPECT_TRUE(c.capture(this->h.capture_timeout())) << "no capture after a split one";
}

TYPED_TEST_P(LinearCcdArrayContract, SplitCaptureIntegratesAfterItsBegin) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  LinearCcdArray& c = this->ccd();
  const auto integration = std::chrono::milliseconds(2);
  ASSERT_TRUE(c.set_integration_time(integration));
  const LineSet a = this->capture_ok();
  const bool scene = this->h.illuminate(true);
  const Nanoseconds before = this->h.clock().now();
  ASSERT_TRUE(c.begin_capture(this->h.capture_timeout()));
  auto b = c.finish_capture();
  ASSERT_TRUE(b) << b.error().describe();
  EXPECT_EQ(b->sequence, a.sequence + 1);
  EXPECT_GE(b->timestamp - before, integration) << "integration started after begin_capture";
  EXPECT_LE(b->timestamp, this->h.clock().now());
  ASSERT_EQ(b->lines.size(), c.unit_count());
  if (!scene) return;
  for (std::size_t u = 0; u < b->lines.size(); ++u)
    EXPECT_GT(this->max_light(b->lines[u]), this->max_light(a.lines[u]) + 100)
        << "unit " << u << ": the light on at begin_capture is not in the set";
}

TYPED_TEST_P(LinearCcdArrayContract, SplitCaptureTimeoutIsRetryable) {
  this->bring_up();
  if (this->HasFatalFailure()) return;
  LinearCcdArray& c = this->ccd();
  if (!this->h.inject_timeout(true)) GTEST_SKIP() << "cannot inject a timeout";
  // The timeout may show at the begin (a board that cannot start) or at the
  // finish (no frame); either way it is retryable and nothing stays begun.
  const auto split = [&]() -> Result<LineSet> {
    if (auto b = c.begin_capture(this->h.capture_timeout()); !b) return fail(b.error());
    return c.finish_capture();
  };
  const Result<LineSet> r = split();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout) << r.error().describe();
  EXPECT_TRUE(r.error().retryable);
  EXPECT_FALSE(c.capture_begun());
  ASSERT_TRUE(this->h.inject_timeout(false));
  EXPECT_TRUE(c.capture(this->h.capture_timeout())) << "did not recover";
}

TYPED_TEST_P(LinearCcdArrayContract, LifecycleRefusesCallsInTheWrongState) {
  expect_wrong_state_calls_refused(this->ccd());
}

TYPED_TEST_P(LinearCcdArrayContract, LifecycleFailureRule) {
  // A board that can be unplugged fails its deactivate that way (its
  // timeout fault reaches only the frame endpoint); otherwise the timeout.
  if constexpr (requires { this->h.unplug(); }) {
    expect_failure_rule(
        this->ccd(), [this](bool on) { return on ? this->h.unplug() : true; }, false);
  } else {
    expect_failure_rule(this->ccd(), [this](bool on) { return this->h.inject_timeout(on); });
  }
}

REGISTER_TYPED_TEST_SUITE_P(LinearCcdArrayContract, DescribesItselfWithoutIo,
                            EveryCallIsRefusedInTheWrongState,
                            CapturesOneLinePerUnitWithTheRawLayout, SequenceAndTimestampsAdvance,
                            IntegrationTimeOutsideLimitsIsRefused, LightLowersTheRawSignal,
                            DroppedFrameShowsAsASequenceGap, TimeoutIsRetryable,
                            DeactivateStopsCapture, SplitCaptureIsRefusedOutOfOrder,
                            SplitCaptureIntegratesAfterItsBegin, SplitCaptureTimeoutIsRetryable,
                            LifecycleRefusesCallsInTheWrongState, LifecycleFailureRule);

}  // namespace ypsrig::drivers::contract
