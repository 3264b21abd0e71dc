// The JSON record: OpenHTF's shape, exact round trip, deterministic bytes,
// and clear errors for a malformed record.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "../../reports/sample_records.hpp"
#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {
namespace {

using testing::Kind;
using testing::sample_record;

TEST(RecordJson, RoundTripIsByteIdenticalForEveryKindOfRun) {
  for (Kind k : {Kind::kPassing, Kind::kFailing, Kind::kErroring}) {
    const std::string first = to_json(sample_record(k));
    const std::string second = to_json(from_json(first));
    EXPECT_EQ(first, second);
  }
}

TEST(RecordJson, RoundTripKeepsDoublesExactly) {
  Record r = sample_record(Kind::kPassing);
  // Values whose shortest decimal form needs all 17 digits.
  r.phases[1].measurements[0].measured_value = 0.1 + 0.2;
  r.phases[1].poses[0].solved[0] = 1.0 / 3.0;
  r.phases[1].poses[0].observations[0].u_px = 1e-310;  // subnormal
  const Record back = from_json(to_json(r));
  EXPECT_EQ(back.phases[1].measurements[0].measured_value, 0.1 + 0.2);
  EXPECT_EQ(back.phases[1].poses[0].solved[0], 1.0 / 3.0);
  EXPECT_EQ(back.phases[1].poses[0].observations[0].u_px, 1e-310);
}

TEST(RecordJson, NaNIsNullAndReadsBackAsNaN) {
  const Record r = sample_record(Kind::kFailing);
  const auto j = nlohmann::json::parse(to_json(r));
  EXPECT_TRUE(j["phases"][2]["ypsrig"]["poses"][5]["solved"][0].is_null());
  const Record back = from_json(to_json(r));
  EXPECT_TRUE(std::isnan(back.phases[2].poses[5].solved[0]));
  EXPECT_FALSE(back.phases[2].poses[5].solved_ok());
}

TEST(RecordJson, MeasurementsKeyedByNameWithOpenHtfValidatorsAndYpsrigExtras) {
  const auto j = nlohmann::json::parse(to_json(sample_record(Kind::kFailing)));
  EXPECT_EQ(j["outcome"], "FAIL");
  const auto& m = j["phases"][1]["measurements"]["point_error_max_mm"];
  EXPECT_EQ(m["name"], "point_error_max_mm");
  EXPECT_EQ(m["units"]["code"], "MMT");
  EXPECT_EQ(m["units"]["suffix"], "mm");
  // The sample's limit: [0, 3] with a 0.3 marginal band inside each bound.
  EXPECT_EQ(m["validators"][0], "0 <= Marginal:0.3 <= x <= Marginal:2.7 <= 3");
  // What OpenHTF leaves out, under "ypsrig": structured limits, marginal, retries.
  EXPECT_EQ(m["ypsrig"]["limits"]["max"], 3.0);
  EXPECT_TRUE(m["ypsrig"].contains("marginal"));
  EXPECT_EQ(j["phases"][2]["measurements"]["point_error_max_mm"]["ypsrig"]["retry_count"], 1);
  EXPECT_EQ(j["ypsrig"]["attachments"]["procedure"]["ypsrig"]["sha256"].get<std::string>().size(),
            64u);
  // Both clocks of a phase: wall (epoch ms) and station (ns).
  EXPECT_EQ(j["phases"][1]["ypsrig"]["station_start_ns"], 2000000000);
  EXPECT_EQ(j["phases"][1]["descriptor_id"], j["phases"][2]["descriptor_id"])
      << "one descriptor for every attempt of a step";
  EXPECT_NE(j["phases"][0]["descriptor_id"], j["phases"][1]["descriptor_id"]);
}

TEST(RecordJson, ValidatorStringsAreOpenHtfs) {
  Limits l;
  l.max = 3;
  EXPECT_EQ(l.validators(), std::vector<std::string>{"x <= 3"});
  l.marginal = 0.2;
  EXPECT_EQ(l.validators(), std::vector<std::string>{"x <= Marginal:2.8 <= 3"});
  l.min = 1;
  EXPECT_EQ(l.validators(),
            std::vector<std::string>{"1 <= Marginal:1.2 <= x <= Marginal:2.8 <= 3"});
  Limits e;
  e.equals = 4;
  EXPECT_EQ(e.validators(), std::vector<std::string>{"x == 4"});
  e.tolerance = 0.1;
  EXPECT_EQ(e.validators(), std::vector<std::string>{"3.9 <= x <= 4.1"});
  e.marginal = 0.02;
  EXPECT_EQ(e.validators(),
            std::vector<std::string>{"3.9 <= Marginal:3.92 <= x <= Marginal:4.08 <= 4.1"});
}

TEST(RecordJson, ATimedOutStepIsTimeoutWithANullPhaseResult) {
  Record r = sample_record(Kind::kErroring);
  r.phases[1].outcome = Outcome::kTimeout;
  r.outcome = Outcome::kTimeout;
  const auto j = nlohmann::json::parse(to_json(r));
  EXPECT_EQ(j["outcome"], "TIMEOUT");
  EXPECT_EQ(j["phases"][1]["outcome"], "ERROR") << "OpenHTF's phase outcomes have no TIMEOUT";
  EXPECT_TRUE(j["phases"][1]["result"]["phase_result"].is_null()) << "OpenHTF's timeout";
  EXPECT_EQ(j["phases"][1]["ypsrig"]["outcome"], "TIMEOUT");
  EXPECT_EQ(from_json(to_json(r)).phases[1].outcome, Outcome::kTimeout);
}

TEST(RecordJson, AttachmentsBelongToTheirPhase) {
  Record r = sample_record(Kind::kFailing);
  r.attachments.push_back({"calibration.yaml", "/runs/calibration.yaml", "application/yaml",
                           std::string(64, 'd'), 99, std::string(40, 'e'), "accuracy", 2});
  const auto j = nlohmann::json::parse(to_json(r));
  const auto& a = j["phases"][2]["attachments"]["calibration.yaml"];
  EXPECT_EQ(a["mimetype"], "application/yaml");
  EXPECT_EQ(a["sha1"], std::string(40, 'e'));
  EXPECT_EQ(a["ypsrig"]["path"], "/runs/calibration.yaml") << "by reference, not inline data";
  EXPECT_TRUE(j["phases"][1]["attachments"].empty()) << "attempt 1 has none";
  EXPECT_TRUE(j["ypsrig"]["attachments"].contains("procedure")) << "the run's inputs";
  const Record back = from_json(to_json(r));
  ASSERT_EQ(back.attachments.size(), 2u);
  EXPECT_EQ(back.attachments[1].step, "accuracy");
  EXPECT_EQ(back.attachments[1].attempt, 2);
}

TEST(RecordJson, ModelsPlacementsAndLogLevelsRoundTrip) {
  const Record r = sample_record(Kind::kFailing);
  const Record back = from_json(to_json(r));
  ASSERT_EQ(back.sensor_models.size(), 1u);
  EXPECT_EQ(back.sensor_models[0], r.sensor_models[0]);
  ASSERT_EQ(back.placements.size(), 2u);
  EXPECT_EQ(back.placements[1].mount, r.placements[1].mount);
  EXPECT_EQ(back.placements[1].rms_mm, r.placements[1].rms_mm);
  ASSERT_EQ(back.log_records.size(), r.log_records.size());
  EXPECT_EQ(back.log_records[1].level, LogLevel::kWarning)
      << "written as OpenHTF's 30, read back by name";
}

TEST(RecordJson, AFormat1RecordIsRefusedSayingHowToGetANewOne) {
  // Format 1 (before the OpenHTF layout): top-level "format", no "ypsrig".
  auto j = nlohmann::json::parse(to_json(sample_record(Kind::kPassing)));
  j.erase("ypsrig");
  j["format"] = "ypsrig-record-1";
  try {
    (void)from_json(j.dump());
    FAIL() << "read a format-1 record as format 2";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ypsrig report RUN"), std::string::npos) << e.what();
  }
}

TEST(RecordJson, LogLevelsByNameStillRead) {
  auto j = nlohmann::json::parse(to_json(sample_record(Kind::kPassing)));
  j["log_records"][0]["level"] = "INFO";
  EXPECT_EQ(from_json(j.dump()).log_records[0].level, LogLevel::kInfo);
}

TEST(RecordJson, EveryMetricUnitHasAnUneceCode) {
  // The units of procedures/README.md's metric table.
  for (const char* u : {"mm", "deg", "px", "1", "counts"})
    EXPECT_FALSE(unit_for(u).code.empty()) << u;
  EXPECT_EQ(unit_for("1").code, "C62");
  EXPECT_EQ(unit_for("furlong").code, "") << "unknown: suffix kept, no code";
  EXPECT_EQ(unit_for("furlong").suffix, "furlong");
}

TEST(RecordJson, RenderingTwiceGivesTheSameBytes) {
  EXPECT_EQ(to_json(sample_record(Kind::kFailing)), to_json(sample_record(Kind::kFailing)));
}

TEST(RecordJson, MalformedRecordNamesThePathAndWhatWasExpected) {
  auto j = nlohmann::json::parse(to_json(sample_record(Kind::kPassing)));
  j["phases"][1]["measurements"]["point_error_max_mm"]["ypsrig"]["outcome"] = "MAYBE";
  try {
    (void)from_json(j.dump());
    FAIL() << "accepted an unknown outcome";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("$.phases[1].measurements.point_error_max_mm.ypsrig.outcome"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("MAYBE"), std::string::npos) << what;
    EXPECT_NE(what.find("PASS"), std::string::npos) << what;
  }
  j = nlohmann::json::parse(to_json(sample_record(Kind::kPassing)));
  j.erase("dut_id");
  EXPECT_THROW((void)from_json(j.dump()), std::invalid_argument);
  EXPECT_THROW((void)from_json("{not json"), std::invalid_argument);
}

TEST(RecordJson, PoseErrorsFromTruthAndSolved) {
  PoseSample p;
  p.truth = {1, 2, 3, 1, 0, 0, 0};
  const double a = 0.1;  // rad about x
  p.solved = {4, 6, 3, std::cos(a / 2), std::sin(a / 2), 0, 0};
  p.status = "ok";
  EXPECT_DOUBLE_EQ(p.position_error_norm_mm(), 5.0);
  constexpr double kRoundOffRad = 1e-12;  // sin/cos of a/2 and back: round-off only
  EXPECT_NEAR(p.rotation_error_rad(), a, kRoundOffRad);
}

}  // namespace
}  // namespace ypsrig::reports
