// The `ccd: {driver: usb, ...}` section: defaults, hex VID:PID, and errors
// that name the line and what was expected.
#include <gtest/gtest.h>

#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/config/usb_ccd_config.hpp"

namespace ypsrig::rig {
namespace {

drivers::UsbCcdArrayOptions parse_ccd_options(const std::string& text) {
  const YamlNode root = YamlNode::load_string(text, "rig.yaml");
  return parse_usb_ccd(root.at("ccd"), solver::paper_prototype_sensor());
}

TEST(UsbCcdConfig, DefaultsAreTheDesignsBoard) {
  const auto o = parse_ccd_options("ccd: {driver: usb}\n");
  EXPECT_EQ(o.link.vid, 0x1d50);
  EXPECT_EQ(o.link.pid, 0x6130);
  EXPECT_TRUE(o.link.serial.empty());
  EXPECT_EQ(o.expected_units, 3u);
  EXPECT_EQ(o.geometry.raw_elements, 3694);
}

TEST(UsbCcdConfig, ReadsHexIdsSerialAndTiming) {
  const auto o = parse_ccd_options(
      "ccd: {driver: usb, vid: 0x1234, pid: 0xabcd, serial: YPSB-000123,\n"
      "      master_clock_hz: 800000, integration_us: 250, transfers: 6}\n");
  EXPECT_EQ(o.link.vid, 0x1234);
  EXPECT_EQ(o.link.pid, 0xabcd);
  EXPECT_EQ(o.link.serial, "YPSB-000123");
  EXPECT_EQ(o.master_clock_hz, 800000u);
  EXPECT_EQ(o.integration.count(), 250);
  EXPECT_EQ(o.stream_transfers, 6);
}

TEST(UsbCcdConfig, OutOfRangeValueNamesLineKeyAndRange) {
  try {
    (void)parse_ccd_options("rig: x\nccd: {driver: usb, pid: 0x10000}\n");
    FAIL() << "accepted a 17-bit PID";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.where().line, 2) << e.what();
    EXPECT_NE(std::string(e.what()).find("0..65535"), std::string::npos) << e.what();
  }
}

TEST(UsbCcdConfig, UnknownKeyIsRefused) {
  EXPECT_THROW((void)parse_ccd_options("ccd: {driver: usb, endpoint: 0x81}\n"), ConfigError);
}

}  // namespace
}  // namespace ypsrig::rig
