// The board firmware state machine (UsbBoardEmulator) driven directly, without
// any transport: the device side of PROTOCOL.md.
#include <gtest/gtest.h>

#include <vector>

#include "ypsrig/drivers/sim/usb_board_emulator.hpp"

namespace ypsrig::drivers::sim {
namespace {

using usb::Request;

UsbSetup vendor_out(Request r, std::uint16_t value = 0, std::uint16_t length = 0) {
  return {usb::kRequestTypeOut, static_cast<std::uint8_t>(r), value, usb::kInterface, length};
}
UsbSetup vendor_in(Request r, std::uint16_t length) {
  return {usb::kRequestTypeIn, static_cast<std::uint8_t>(r), 0, usb::kInterface, length};
}

class BoardEmulator : public ::testing::Test {
 protected:
  UsbBoardConfig cfg_;
  UsbBoardEmulator board_{cfg_, test_pattern_renderer(cfg_.elements_per_line, cfg_.adc_bits)};
  usb::FrameGeometry geometry_{cfg_.units, cfg_.elements_per_line, usb::kHeaderBytes};

  usb::Status status() {
    auto r = board_.control(vendor_in(Request::kGetStatus, 16), {});
    EXPECT_FALSE(r.stall);
    auto s = usb::decode_status(r.data);
    EXPECT_TRUE(s);
    return *s;
  }
  void arm_and_trigger(std::uint16_t frames) {
    ASSERT_FALSE(board_.control(vendor_out(Request::kArm, frames), {}).stall);
    ASSERT_FALSE(board_.control(vendor_out(Request::kTrigger), {}).stall);
  }
  usb::FrameHeader read_frame() {
    auto r = board_.bulk_in(usb::kFrameEndpoint, usb::transfer_bytes(geometry_));
    EXPECT_EQ(r.status, UsbBulkStatus::kData);
    auto h = usb::decode_frame(r.data, geometry_, nullptr);
    EXPECT_TRUE(h) << (h ? "" : h.error().describe());
    return h ? *h : usb::FrameHeader{};
  }
};

TEST_F(BoardEmulator, IdentifiesItselfConsistently) {
  auto r = board_.control(vendor_in(Request::kIdentify, 32), {});
  ASSERT_FALSE(r.stall);
  auto id = usb::decode_identity(r.data);
  ASSERT_TRUE(id);
  EXPECT_EQ(id->serial, cfg_.serial);
  EXPECT_EQ(id->units, 3);
  EXPECT_EQ(id->frame_bytes, 22200u);
  EXPECT_TRUE(usb::validate_identity(*id));
}

TEST_F(BoardEmulator, RefusesOutOfRangeTimingWithAStallAndSaysWhy) {
  const auto bad = usb::encode_timing({5, 2'000'000});  // below the 10 us minimum
  EXPECT_TRUE(board_.control(vendor_out(Request::kSetTiming, 0, 8), bad).stall);
  const usb::Status s = status();
  EXPECT_EQ(s.last_error, usb::BoardError::kOutOfRange);
  EXPECT_EQ(s.integration_us, cfg_.integration_us) << "a refused request changes nothing";
  EXPECT_EQ(status().last_error, usb::BoardError::kNone) << "GET_STATUS clears last_error";
}

TEST_F(BoardEmulator, ProducesExactlyTheArmedFramesThenGoesIdle) {
  const auto t = usb::encode_timing({2000, 2'000'000});
  ASSERT_FALSE(board_.control(vendor_out(Request::kSetTiming, 0, 8), t).stall);
  EXPECT_EQ(board_.bulk_in(usb::kFrameEndpoint, 1 << 15).status, UsbBulkStatus::kNothing)
      << "no frame before ARM + TRIGGER";
  arm_and_trigger(2);
  const auto a = read_frame();
  const auto b = read_frame();
  EXPECT_EQ(b.sequence, a.sequence + 1);
  EXPECT_EQ(a.integration_us, 2000u);
  // Frame period = max(integration, readout 4 * 3694 / 2 MHz = 7388 us).
  EXPECT_EQ(b.timestamp_us - a.timestamp_us, 7388u);
  EXPECT_EQ(board_.state(), usb::BoardState::kIdle);
  EXPECT_EQ(board_.bulk_in(usb::kFrameEndpoint, 1 << 15).status, UsbBulkStatus::kNothing);
}

TEST_F(BoardEmulator, ArmWhileAcquiringIsAWrongStateStall) {
  arm_and_trigger(0);
  EXPECT_TRUE(board_.control(vendor_out(Request::kArm, 1), {}).stall);
  EXPECT_EQ(status().last_error, usb::BoardError::kWrongState);
  EXPECT_FALSE(board_.control(vendor_out(Request::kStop), {}).stall);
  EXPECT_EQ(board_.state(), usb::BoardState::kIdle);
}

TEST_F(BoardEmulator, StallHaltsTheEndpointUntilClearHalt) {
  arm_and_trigger(1);
  board_.stall_next_read();
  EXPECT_EQ(board_.bulk_in(usb::kFrameEndpoint, 1 << 15).status, UsbBulkStatus::kStall);
  EXPECT_EQ(board_.bulk_in(usb::kFrameEndpoint, 1 << 15).status, UsbBulkStatus::kStall);
  EXPECT_TRUE(board_.clear_halt(usb::kFrameEndpoint));
  EXPECT_EQ(read_frame().sequence, 0u);
}

TEST_F(BoardEmulator, CorruptTruncateAndGapFaultsShowInTheFrames) {
  arm_and_trigger(0);
  board_.corrupt_next_crc();
  auto r = board_.bulk_in(usb::kFrameEndpoint, 1 << 15);
  EXPECT_EQ(usb::check_frame(r.data, geometry_), usb::FrameDefect::kBadCrc);
  board_.truncate_next_frame(1000);
  r = board_.bulk_in(usb::kFrameEndpoint, 1 << 15);
  EXPECT_EQ(r.data.size(), 1000u);
  EXPECT_EQ(usb::check_frame(r.data, geometry_), usb::FrameDefect::kShort);
  const auto before = read_frame();
  board_.lose_frames_in_transport(3);
  const auto after = read_frame();
  EXPECT_EQ(after.sequence, before.sequence + 4);
  EXPECT_EQ(after.flags & usb::kFrameDropped, 0);
  board_.drop_frames_on_board(2);
  const auto dropped = read_frame();
  EXPECT_EQ(dropped.sequence, after.sequence + 3);
  EXPECT_NE(dropped.flags & usb::kFrameOverrun, 0);
  EXPECT_EQ(dropped.dropped_count, 2);
}

TEST_F(BoardEmulator, DisconnectsAfterTheRequestedFrames) {
  arm_and_trigger(0);
  board_.disconnect_after(2);
  read_frame();
  read_frame();
  EXPECT_FALSE(board_.connected());
  EXPECT_EQ(board_.bulk_in(usb::kFrameEndpoint, 1 << 15).status, UsbBulkStatus::kNoDevice);
  EXPECT_TRUE(board_.control(vendor_in(Request::kGetStatus, 16), {}).no_device);
}

TEST_F(BoardEmulator, WithheldFrameKeepsTheReadPendingUntilCancelled) {
  arm_and_trigger(0);
  board_.withhold_next_frame();
  EXPECT_EQ(board_.bulk_in(usb::kFrameEndpoint, 1 << 15).status, UsbBulkStatus::kNothing);
  EXPECT_EQ(board_.bulk_in(usb::kFrameEndpoint, 1 << 15).status, UsbBulkStatus::kNothing);
  board_.bulk_cancelled(usb::kFrameEndpoint);
  EXPECT_EQ(read_frame().sequence, 0u) << "the withheld exposure used no sequence number";
}

TEST_F(BoardEmulator, ServesTheSerialAsAStringDescriptor) {
  auto r = board_.control({0x80, 0x06, 0x0303, 0x0409, 255}, {});
  ASSERT_FALSE(r.stall);
  ASSERT_EQ(r.data.size(), 2 + 2 * cfg_.serial.size());
  EXPECT_EQ(r.data[2], cfg_.serial[0]);
}

}  // namespace
}  // namespace ypsrig::drivers::sim
