// Qualification files (rig/config/qualification_file.hpp): the text round
// trip, the errors a broken file gets, the rig and LED-bank match, expiry.
#include <gtest/gtest.h>

#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/config/file_kind.hpp"
#include "ypsrig/rig/config/qualification_file.hpp"

namespace ypsrig::rig {
namespace {

QualificationFile sample_qualification() {
  QualificationFile q;
  q.qualified_utc = "2026-12-17T08:00:00.000Z";
  q.valid_until_utc = "2027-03-17T08:00:00.000Z";
  q.rig = {"bench-a", "", "/rigs/a.yaml", "ab12"};
  q.procedure = {"rig-qualification", "2", "/p.yaml", "cd34"};
  q.calibration = {"", "", "/cal.yaml", "ef56"};
  q.run_uuid = "3d187ae7-bf18-44f2-8255-22637b607eca";
  q.run_id = 4;
  q.journal = "/runs/journal.db";
  q.software_version = "0.1.0";
  q.leds = {{"L1", {-500.125, 0.1, 2100}, 0.03},
            {"L2", {0, 1.0 / 3.0, 2101}, 0.02},
            {"L3", {500, -0.5, 2099.75}, 1}};
  q.stage_position_mm = 0.05;
  q.stage_attitude_deg = 0.0014;
  q.results = {{"survey", "survey_rms_px", "px", 0.049}};
  return q;
}

QualificationFile parse_qualification_text(const std::string& text) {
  return parse_qualification_file(YamlNode::load_string(text, "q.yaml"));
}

TEST(QualificationFile, TextRoundTripsExactly) {
  const auto q = sample_qualification();
  const std::string text = qualification_file_text(q);
  const auto doc = YamlNode::load_string(text, "q.yaml");
  EXPECT_EQ(detect_file_kind(doc), FileKind::kQualification);
  const auto back = parse_qualification_file(doc);
  EXPECT_EQ(qualification_file_text(back), text) << "same bytes: deterministic";
  EXPECT_EQ(back.rig.name, "bench-a");
  EXPECT_EQ(back.run_id, 4);
  ASSERT_EQ(back.leds.size(), 3u);
  EXPECT_EQ(back.leds[1].position_world_mm.y(), 1.0 / 3.0) << "shortest round-trip numbers";
  EXPECT_EQ(*back.stage_position_mm, 0.05);
  ASSERT_EQ(back.results.size(), 1u);
  EXPECT_EQ(back.results[0].unit, "px");
}

TEST(QualificationFile, BrokenFilesNameTheFieldAndWhatWasExpected) {
  const std::string good = qualification_file_text(sample_qualification());
  const auto fails_with = [&](std::string from, std::string to, const std::string& what) {
    std::string text = good;
    const auto at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    try {
      (void)parse_qualification_text(text);
      ADD_FAILURE() << "accepted: " << to;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("q.yaml:"), std::string::npos) << e.what();
    }
  };
  fails_with("2027-03-17T08:00:00.000Z", "2026-01-01T00:00:00.000Z", "a time after qualified_utc");
  fails_with("2027-03-17T08:00:00.000Z", "2027-02-30T08:00:00.000Z", "a real date and time");
  fails_with("2027-03-17T08:00:00.000Z", "next spring", "an ISO 8601 UTC time");
  fails_with("{name: \"L2\"", "{name: \"L1\"", "a name no other LED has");
  fails_with("u_mm: 1}", "u_mm: -1}", "a standard uncertainty in mm >= 0");
  fails_with("position_mm: 0.05", "position_mm: .nan", "a standard uncertainty in mm >= 0");
  fails_with("xyz: [500, -0.5, 2099.75]", "xyz: [500, -0.5]", "[X, Y, Z] in world mm");
  fails_with("software_version:", "colour: red\nsoftware_version:", "colour");
  fails_with("ypsrig-qualification-1", "ypsrig-qualification-9", "'ypsrig-qualification-1'");
}

TEST(QualificationFile, ItQualifiesOneRigAndItsLedBankUntilItsDate) {
  const auto q = sample_qualification();
  EXPECT_EQ(qualification_mismatch(q, "bench-a", {"L1", "L2", "L3"}), "");
  EXPECT_EQ(qualification_mismatch(q, "bench-b", {"L1", "L2", "L3"}),
            "it qualifies rig 'bench-a', not 'bench-b'");
  EXPECT_EQ(qualification_mismatch(q, "bench-a", {"L1", "L2"}), "it has 3 LEDs, the rig 2");
  EXPECT_EQ(qualification_mismatch(q, "bench-a", {"L1", "L3", "L2"}),
            "its LED 2 is 'L2', the rig's 'L3'");
  const auto until = *parse_iso_utc(q.valid_until_utc);
  EXPECT_FALSE(expired(q, until));
  EXPECT_TRUE(expired(q, until + 1));
}

}  // namespace
}  // namespace ypsrig::rig
