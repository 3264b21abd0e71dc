// UsbCcdArray on the emulated board through real libusb (umockdev): capture,
// one test per transport fault with the driver's expected behaviour, and the
// shared LinearCcdArray contract suite on a board that renders SimWorld lines.
#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <vector>

#include "../contract/linear_ccd_array_contract.hpp"
#include "../unit/drivers/sim_test_world.hpp"
#include "umockdev_board.hpp"
#include "ypsrig/drivers/sim/sim_world.hpp"
#include "ypsrig/drivers/sim/usb_board_emulator.hpp"
#include "ypsrig/drivers/usb/usb_ccd_array.hpp"

namespace ypsrig::drivers {
namespace {

using namespace std::chrono_literals;
using sim::UsbBoardConfig;
using sim::UsbBoardEmulator;

// Real time: libusb waits on the wall clock. Short, since libusb busy-polls
// the emulated device while a transfer is pending.
constexpr Nanoseconds kCaptureTimeout = 300ms;
constexpr Nanoseconds kFaultTimeout = 100ms;

// A board drawing the deterministic test pattern, on real time.
class UsbCcdArrayTest : public ::testing::Test {
 protected:
  UsbBoardConfig cfg_;
  UsbBoardEmulator board_{cfg_, sim::test_pattern_renderer(cfg_.elements_per_line, cfg_.adc_bits)};
  emulation::EmulatedUsbBus bus_;
  SteadyClock clock_;
  std::unique_ptr<UsbCcdArray> ccd_;

  void SetUp() override {
    bus_.add_board(board_, usb::kDefaultVid, usb::kDefaultPid);
    ccd_ = std::make_unique<UsbCcdArray>(UsbCcdArrayOptions{}, clock_);
  }
  void TearDown() override { ccd_.reset(); }  // before the bus goes
  void bring_up() {
    auto c = ccd_->configure();
    ASSERT_TRUE(c) << c.error().describe();
    ASSERT_TRUE(ccd_->activate());
  }
  LineSet capture_ok() {
    auto r = ccd_->capture(kCaptureTimeout);
    EXPECT_TRUE(r) << (r ? "" : r.error().describe());
    return r ? *r : LineSet{};
  }
  // What the pattern renderer draws for `sequence`, unit by unit.
  std::vector<std::vector<std::uint16_t>> pattern(std::uint32_t sequence) {
    std::vector<std::uint16_t> all(std::size_t{cfg_.units} * cfg_.elements_per_line);
    sim::test_pattern_renderer(cfg_.elements_per_line, cfg_.adc_bits)(
        {sequence, 0, static_cast<std::uint32_t>(ccd_->integration_time().count())}, all);
    std::vector<std::vector<std::uint16_t>> lines(cfg_.units);
    for (std::size_t u = 0; u < lines.size(); ++u) {
      lines[u].assign(all.begin() + static_cast<std::ptrdiff_t>(u * cfg_.elements_per_line),
                      all.begin() + static_cast<std::ptrdiff_t>((u + 1) * cfg_.elements_per_line));
    }
    return lines;
  }
};

class UsbCcdArrayCapture : public UsbCcdArrayTest {};
class UsbCcdArrayFaults : public UsbCcdArrayTest {};

TEST_F(UsbCcdArrayCapture, ConfigureIdentifiesTheBoard) {
  bring_up();
  EXPECT_EQ(ccd_->identity().serial, cfg_.serial);
  EXPECT_EQ(ccd_->identity().units, 3);
  EXPECT_EQ(ccd_->full_scale(), 65535);
}

TEST_F(UsbCcdArrayCapture, ABoardWithOtherGeometryIsRefusedAtConfigure) {
  UsbCcdArrayOptions o;
  o.expected_units = 4;
  UsbCcdArray wrong(o, clock_);
  auto r = wrong.configure();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kProtocol);
  EXPECT_EQ(wrong.state(), LifecycleState::kUnconfigured);
}

TEST_F(UsbCcdArrayCapture, DeliversTheBoardsLinesBitForBit) {
  bring_up();
  const LineSet a = capture_ok();
  EXPECT_EQ(a.lines, pattern(static_cast<std::uint32_t>(a.sequence)));
  const LineSet b = capture_ok();
  EXPECT_EQ(b.sequence, a.sequence + 1);
  EXPECT_EQ(b.lines, pattern(static_cast<std::uint32_t>(b.sequence)));
  EXPECT_EQ(b.flags, 0u);
}

TEST_F(UsbCcdArrayCapture, IntegrationTimeReachesTheBoard) {
  bring_up();
  ASSERT_TRUE(ccd_->set_integration_time(1234us));
  EXPECT_EQ(capture_ok().integration, 1234us);
}

TEST_F(UsbCcdArrayCapture, StreamsInOrderWithSeveralTransfersInFlight) {
  bring_up();
  ASSERT_TRUE(ccd_->start_stream());
  std::uint64_t first = 0;
  for (int i = 0; i < 12; ++i) {
    auto s = ccd_->next(kCaptureTimeout);
    ASSERT_TRUE(s) << s.error().describe();
    if (i == 0) first = s->sequence;
    EXPECT_EQ(s->sequence, first + static_cast<std::uint64_t>(i));
    EXPECT_EQ(s->lines, pattern(static_cast<std::uint32_t>(s->sequence)));
  }
  EXPECT_GE(bus_.counters().max_pending_bulk, 3);
  EXPECT_FALSE(ccd_->capture(kCaptureTimeout)) << "capture refused while streaming";
  ASSERT_TRUE(ccd_->stop_stream());
  EXPECT_EQ(board_.state(), usb::BoardState::kIdle);
  EXPECT_TRUE(ccd_->capture(kCaptureTimeout)) << "single captures work after the stream";
}

// ---- one test per fault ----

TEST_F(UsbCcdArrayFaults, StallIsClearedAndTheCaptureSucceeds) {
  bring_up();
  const LineSet before = capture_ok();
  board_.stall_next_read();
  const LineSet s = capture_ok();
  EXPECT_EQ(s.sequence, before.sequence + 1) << "the frame held behind the stall is delivered";
  EXPECT_EQ(s.flags, 0u);
  EXPECT_EQ(board_.counters().clear_halts, 1u);
  EXPECT_EQ(ccd_->stats().stalls_cleared, 1u);
}

TEST_F(UsbCcdArrayFaults, TimeoutIsRetryableAndTheNextCaptureWorks) {
  bring_up();
  const LineSet before = capture_ok();
  board_.withhold_next_frame();
  auto r = ccd_->capture(kFaultTimeout);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout) << r.error().describe();
  EXPECT_TRUE(r.error().retryable);
  EXPECT_EQ(ccd_->stats().timeouts, 1u);
  EXPECT_EQ(board_.state(), usb::BoardState::kIdle) << "the driver STOPped the board to resync";
  const LineSet after = capture_ok();
  EXPECT_EQ(after.sequence, before.sequence + 1) << "the lost exposure took no number";
  EXPECT_FALSE(after.has(kLineSetSequenceGap));
}

TEST_F(UsbCcdArrayFaults, DisconnectMidStreamIsReportedAsSuchAndSticks) {
  bring_up();
  ASSERT_TRUE(ccd_->start_stream());
  board_.disconnect_after(3);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(ccd_->next(kCaptureTimeout)) << "frame " << i;
  auto r = ccd_->next(kCaptureTimeout);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDisconnected) << r.error().describe();
  EXPECT_FALSE(r.error().retryable);
  EXPECT_FALSE(ccd_->streaming());
  auto again = ccd_->capture(kCaptureTimeout);
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, ErrorCode::kDisconnected);
  EXPECT_FALSE(ccd_->set_integration_time(1ms));
}

TEST_F(UsbCcdArrayFaults, BadCrcFrameIsDiscardedAndAFreshExposureDelivered) {
  bring_up();
  const LineSet before = capture_ok();
  board_.corrupt_next_crc();
  const LineSet s = capture_ok();
  EXPECT_EQ(ccd_->stats().crc_errors, 1u);
  EXPECT_EQ(ccd_->stats().frames_discarded, 1u);
  EXPECT_EQ(s.sequence, before.sequence + 2) << "the corrupted exposure is not delivered";
  EXPECT_EQ(s.lines, pattern(static_cast<std::uint32_t>(s.sequence)));
  EXPECT_FALSE(s.has(kLineSetSequenceGap)) << "a frame the driver discarded is not a lost one";
}

TEST_F(UsbCcdArrayFaults, PersistentCorruptionEndsInARetryableProtocolError) {
  bring_up();
  board_.corrupt_next_crc(10);
  auto r = ccd_->capture(kCaptureTimeout);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kProtocol);
  EXPECT_TRUE(r.error().retryable);
  EXPECT_EQ(ccd_->stats().crc_errors, 3u) << "max_frame_retries (2) + 1 attempts";
}

TEST_F(UsbCcdArrayFaults, ShortFrameIsDiscardedAndAFreshExposureDelivered) {
  bring_up();
  board_.truncate_next_frame(5000);
  const LineSet s = capture_ok();
  EXPECT_EQ(ccd_->stats().short_frames, 1u);
  EXPECT_EQ(s.lines, pattern(static_cast<std::uint32_t>(s.sequence)));
  EXPECT_EQ(s.lines.size(), 3u);
}

TEST_F(UsbCcdArrayFaults, SequenceGapIsFlaggedAndCounted) {
  bring_up();
  const LineSet before = capture_ok();
  board_.lose_frames_in_transport(2);
  const LineSet s = capture_ok();
  EXPECT_EQ(s.sequence, before.sequence + 3);
  EXPECT_TRUE(s.has(kLineSetSequenceGap));
  EXPECT_FALSE(s.has(kLineSetOverrun)) << "the board did not drop them";
  EXPECT_EQ(ccd_->stats().frames_lost, 2u);
  EXPECT_EQ(s.lines, pattern(static_cast<std::uint32_t>(s.sequence))) << "the set itself is good";
  EXPECT_FALSE(capture_ok().has(kLineSetSequenceGap)) << "the flag is for that set only";
}

TEST_F(UsbCcdArrayFaults, BoardSideDropsAreReportedAsOverrunNotTransportLoss) {
  bring_up();
  const LineSet before = capture_ok();
  board_.drop_frames_on_board(2);
  const LineSet s = capture_ok();
  EXPECT_EQ(s.sequence, before.sequence + 3);
  EXPECT_TRUE(s.has(kLineSetOverrun));
  EXPECT_FALSE(s.has(kLineSetSequenceGap)) << "the board accounted for the missing numbers";
  EXPECT_EQ(ccd_->stats().frames_dropped_by_board, 2u);
  EXPECT_EQ(ccd_->stats().frames_lost, 0u);
}

TEST_F(UsbCcdArrayFaults, StallMidStreamIsClearedAndTheStreamResumesInOrder) {
  bring_up();
  ASSERT_TRUE(ccd_->start_stream());
  auto first = ccd_->next(kCaptureTimeout);
  ASSERT_TRUE(first) << first.error().describe();
  board_.stall_next_read();
  std::uint64_t last = first->sequence;
  for (int i = 0; i < 6; ++i) {
    auto s = ccd_->next(kCaptureTimeout);
    ASSERT_TRUE(s) << s.error().describe();
    EXPECT_GT(s->sequence, last);
    last = s->sequence;
  }
  EXPECT_EQ(ccd_->stats().stalls_cleared, 1u);
  EXPECT_TRUE(ccd_->streaming());
}

// ---- the shared contract, on a board that renders the simulated world ----

struct UsbCcdHarness {
  SimClock sim_clock{0.0};
  std::unique_ptr<sim::SimWorld> world =
      std::make_unique<sim::SimWorld>(sim::testing::test_world_config(), sim_clock);
  UsbBoardConfig cfg;
  UsbBoardEmulator board{cfg, sim::sim_world_renderer(*world), &sim_clock};
  emulation::EmulatedUsbBus bus;
  std::unique_ptr<UsbCcdArray> dev;

  UsbCcdHarness() {
    bus.add_board(board, usb::kDefaultVid, usb::kDefaultPid);
    dev = std::make_unique<UsbCcdArray>(UsbCcdArrayOptions{}, sim_clock);
  }
  ~UsbCcdHarness() { dev.reset(); }
  LinearCcdArray& ccd() { return *dev; }
  Clock& clock() { return sim_clock; }
  Nanoseconds capture_timeout() const { return kCaptureTimeout; }
  bool illuminate(bool on) {
    world->all_leds_off();
    if (on) world->set_led(4, true);  // the centre LED, above the sensor
    return true;
  }
  bool inject_dropped_frame() {
    board.lose_frames_in_transport(1);
    return true;
  }
  bool inject_timeout(bool on) {
    board.set_unresponsive(on);
    return true;
  }
  bool unplug() {
    board.disconnect_after(0);
    return true;
  }
};

}  // namespace

namespace contract {
INSTANTIATE_TYPED_TEST_SUITE_P(Usb, LinearCcdArrayContract, ::testing::Types<UsbCcdHarness>);
}  // namespace contract

}  // namespace ypsrig::drivers
