// UsbLink through real libusb calls against the emulated board (umockdev):
// open by VID:PID and serial, control transfers, STALL, bulk frames and an
// asynchronous stream with several transfers in flight.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "umockdev_board.hpp"
#include "ypsrig/drivers/sim/usb_board_emulator.hpp"
#include "ypsrig/drivers/usb/usb_link.hpp"

namespace ypsrig::drivers::usb {
namespace {

using sim::test_pattern_renderer;
using sim::UsbBoardConfig;
using sim::UsbBoardEmulator;

// Short on purpose: libusb busy-polls the emulated fd while a transfer waits.
constexpr Milliseconds kControlTimeout{200};
constexpr Milliseconds kFrameTimeout{300};

class UsbLinkEmulated : public ::testing::Test {
 protected:
  UsbBoardConfig cfg_;
  UsbBoardEmulator board_{cfg_, test_pattern_renderer(cfg_.elements_per_line, cfg_.adc_bits)};
  emulation::EmulatedUsbBus bus_;
  FrameGeometry geometry_{cfg_.units, cfg_.elements_per_line, kHeaderBytes};

  void SetUp() override { bus_.add_board(board_, kDefaultVid, kDefaultPid); }

  std::unique_ptr<UsbLink> open_link() {
    auto link = UsbLink::open(UsbLinkOptions{});
    EXPECT_TRUE(link) << (link ? "" : link.error().describe());
    return link ? std::move(*link) : nullptr;
  }
  void arm(UsbLink& link, std::uint16_t frames) {
    ASSERT_TRUE(link.control_out(kRequestTypeOut, static_cast<std::uint8_t>(Request::kArm), frames,
                                 kInterface, {}, kControlTimeout));
    ASSERT_TRUE(link.control_out(kRequestTypeOut, static_cast<std::uint8_t>(Request::kTrigger), 0,
                                 kInterface, {}, kControlTimeout));
  }
};

TEST_F(UsbLinkEmulated, OpensByVidPidAndReadsTheSerialDescriptor) {
  auto link = open_link();
  ASSERT_NE(link, nullptr);
  EXPECT_EQ(link->serial(), cfg_.serial);
}

TEST_F(UsbLinkEmulated, OpenWithAnotherSerialFailsNamingWhatWasFound) {
  UsbLinkOptions o;
  o.serial = "YPSB-999999";
  auto link = UsbLink::open(o);
  ASSERT_FALSE(link);
  EXPECT_EQ(link.error().code, ErrorCode::kIo);
  EXPECT_NE(link.error().message.find(cfg_.serial), std::string::npos) << link.error().message;
}

TEST_F(UsbLinkEmulated, ControlInReturnsTheIdentity) {
  auto link = open_link();
  ASSERT_NE(link, nullptr);
  std::vector<std::uint8_t> buf(kIdentityBytes);
  auto n = link->control_in(kRequestTypeIn, static_cast<std::uint8_t>(Request::kIdentify), 0,
                            kInterface, buf, kControlTimeout);
  ASSERT_TRUE(n) << n.error().describe();
  ASSERT_EQ(*n, kIdentityBytes);
  auto id = decode_identity(buf);
  ASSERT_TRUE(id);
  EXPECT_EQ(*id, board_.identity());
}

TEST_F(UsbLinkEmulated, ARefusedControlRequestIsAStallError) {
  auto link = open_link();
  ASSERT_NE(link, nullptr);
  const auto bad = encode_timing({1, 2'000'000});
  auto r = link->control_out(kRequestTypeOut, static_cast<std::uint8_t>(Request::kSetTiming), 0,
                             kInterface, bad, kControlTimeout);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDevice);
  EXPECT_TRUE(r.error().retryable);
}

TEST_F(UsbLinkEmulated, BulkInDeliversOneWholeFrame) {
  auto link = open_link();
  ASSERT_NE(link, nullptr);
  arm(*link, 1);
  std::vector<std::uint8_t> buf(transfer_bytes(geometry_));
  auto n = link->bulk_in(kFrameEndpoint, buf, kFrameTimeout);
  ASSERT_TRUE(n) << n.error().describe();
  ASSERT_EQ(*n, geometry_.frame_bytes());
  buf.resize(*n);
  EXPECT_EQ(check_frame(buf, geometry_), FrameDefect::kNone);
}

TEST_F(UsbLinkEmulated, BulkInWithNoFrameDueTimesOutAndTheLinkStaysUsable) {
  auto link = open_link();
  ASSERT_NE(link, nullptr);
  std::vector<std::uint8_t> buf(transfer_bytes(geometry_));
  auto n = link->bulk_in(kFrameEndpoint, buf, Milliseconds(50));
  ASSERT_FALSE(n);
  EXPECT_EQ(n.error().code, ErrorCode::kTimeout);
  EXPECT_EQ(bus_.counters().discarded, 1u) << "libusb discards the timed-out URB";
  arm(*link, 1);
  EXPECT_TRUE(link->bulk_in(kFrameEndpoint, buf, kFrameTimeout));
}

TEST_F(UsbLinkEmulated, StreamKeepsSeveralTransfersInFlightInOrder) {
  auto link = open_link();
  ASSERT_NE(link, nullptr);
  arm(*link, 0);
  constexpr int kInFlight = 4;
  ASSERT_TRUE(link->start_stream(kFrameEndpoint, transfer_bytes(geometry_), kInFlight));
  std::vector<std::uint8_t> buf;
  std::uint32_t expected = 0;
  for (int i = 0; i < 20; ++i) {
    auto n = link->read_stream(buf, kFrameTimeout);
    ASSERT_TRUE(n) << n.error().describe();
    auto h = decode_frame(buf, geometry_, nullptr);
    ASSERT_TRUE(h) << h.error().describe();
    EXPECT_EQ(h->sequence, expected++);
  }
  EXPECT_EQ(link->stream_stats().max_in_flight, kInFlight);
  EXPECT_GE(bus_.counters().max_pending_bulk, 3) << "transfers really queued at the device";
  link->stop_stream();
  EXPECT_FALSE(link->streaming());
}

TEST_F(UsbLinkEmulated, DisconnectIsReportedAndSticky) {
  auto link = open_link();
  ASSERT_NE(link, nullptr);
  board_.disconnect_after(0);
  std::vector<std::uint8_t> buf(kStatusBytes);
  auto n = link->control_in(kRequestTypeIn, static_cast<std::uint8_t>(Request::kGetStatus), 0,
                            kInterface, buf, kControlTimeout);
  ASSERT_FALSE(n);
  EXPECT_EQ(n.error().code, ErrorCode::kDisconnected);
  EXPECT_TRUE(link->disconnected());
  EXPECT_EQ(link->clear_halt(kFrameEndpoint).error().code, ErrorCode::kDisconnected);
}

}  // namespace
}  // namespace ypsrig::drivers::usb
