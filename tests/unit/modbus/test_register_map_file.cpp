#include <gtest/gtest.h>

#include <string>

#include "ypsrig/rig/config/register_map_file.hpp"

namespace rig = ypsrig::rig;
namespace mb = ypsrig::drivers::modbus;

namespace {

const std::string kDir = std::string(YPSRIG_SOURCE_DIR) + "/fixtures";

class ShippedMap : public ::testing::TestWithParam<const char*> {};

TEST_P(ShippedMap, LoadsAndValidates) {
  const auto map = rig::load_register_map_file(rig::resolve_register_map_path(GetParam(), kDir));
  EXPECT_EQ(map.name, GetParam());
  EXPECT_EQ(map.validate(), "");
  EXPECT_FALSE(map.move.empty());
  EXPECT_FALSE(map.stop.empty());
  EXPECT_FALSE(map.home.empty());
  EXPECT_FALSE(map.completion.started.empty()) << "a busy/acknowledge edge is required";
  EXPECT_FALSE(map.status_fields.empty());
}

INSTANTIATE_TEST_SUITE_P(Stages, ShippedMap,
                         ::testing::Values("sim", "oriental-az", "leadshine-path", "moons-opcode"));

TEST(RegisterMapFile, OrientalAzBlockWriteIsOneContiguousRequest) {
  const auto map = rig::load_register_map_file(kDir + "/stages/oriental-az.yaml");
  ASSERT_EQ(map.move.size(), 1u);
  const auto& step = map.move[0];
  EXPECT_EQ(step.kind, mb::StepKind::kBlockWrite);
  ASSERT_EQ(step.writes.size(), 8u);
  EXPECT_EQ(map.fields[static_cast<std::size_t>(step.writes.front().field)].address, 0x0058);
  EXPECT_EQ(map.fields[static_cast<std::size_t>(step.writes.back().field)].address, 0x0066);
  EXPECT_EQ(step.writes[2].source, mb::ValueSource::kTarget);
}

const char* kMinimal = R"(map: t
fields:
  pos: {table: input, address: 0, type: i32, scale: 0.001}
  st: {table: input, address: 2}
  cmd: {address: 10}
bits:
  busy: {field: st, bit: 0}
  in_position: {field: st, bit: 1}
roles: {position: pos}
commands:
  move:
    - write: {field: cmd, value: 1}
completion:
  started: {busy: true}
  done: {busy: false, in_position: true}
)";

std::string with(const std::string& from, const std::string& to) {
  std::string s = kMinimal;
  const auto p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  return s.replace(p, from.size(), to);
}

TEST(RegisterMapFile, MinimalMapParses) {
  const auto map = rig::parse_register_map(rig::YamlNode::load_string(kMinimal, "t.yaml"));
  EXPECT_EQ(map.fields.size(), 3u);
  EXPECT_EQ(map.status_fields.size(), 1u);
}

void expect_error(const std::string& text, const std::string& key_part, int line) {
  try {
    (void)rig::parse_register_map(rig::YamlNode::load_string(text, "t.yaml"));
    FAIL() << "accepted: " << text;
  } catch (const rig::ConfigError& e) {
    EXPECT_NE(e.key().find(key_part), std::string::npos) << e.what();
    EXPECT_EQ(e.where().line, line) << e.what();
    EXPECT_EQ(e.where().file, "t.yaml");
  }
}

TEST(RegisterMapFile, UnknownBitInConditionNamesItsLine) {
  expect_error(with("started: {busy: true}", "started: {bsy: true}"), "completion.started", 14);
}

TEST(RegisterMapFile, WriteToInputRegisterIsRefused) {
  expect_error(with("{field: cmd, value: 1}", "{field: st, value: 1}"), "field", 12);
}

TEST(RegisterMapFile, ValueThatDoesNotFitTheFieldIsRefused) {
  expect_error(with("{field: cmd, value: 1}", "{field: cmd, value: 70000}"), "value", 12);
}

TEST(RegisterMapFile, BadTypeIsRefused) {
  expect_error(with("type: i32", "type: i64"), "fields.pos.type", 3);
}

TEST(RegisterMapFile, MissingEdgeConditionIsRefused) {
  expect_error(with("  started: {busy: true}\n", ""), "completion.started", 14);
}

TEST(RegisterMapFile, NonContiguousBlockWriteIsRefused) {
  std::string text = with("    - write: {field: cmd, value: 1}",
                          "    - block_write: [{field: cmd, value: 1}, {field: cmd2, value: 0}]");
  text = text.replace(text.find("  cmd: {address: 10}"), 20,
                      "  cmd: {address: 10}\n  cmd2: {address: 12}");
  expect_error(text, "block_write", 13);
}

}  // namespace
