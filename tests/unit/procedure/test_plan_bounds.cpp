// Bounded pose plans and confined outputs (issue 13 items 9, 10, 14): every
// plan is refused before its poses are built when it exceeds max_poses, a grid
// step that double precision cannot advance is an error, a random plan that
// cannot be satisfied fails after a bounded number of draws, outputs stay in
// the run's directory, and a duplicated key or a mistyped one is named.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>

#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/procedure/pose_plan.hpp"

namespace ypsrig::rig::procedure {
namespace {

using ::testing::HasSubstr;

constexpr const char* kBoundsHead = "procedure: t\nversion: 1\n";

std::vector<ConfigError> errors_of(const std::string& text) {
  try {
    return parse_procedure(YamlNode::load_string(text, "p.yaml")).errors;
  } catch (const ConfigError& e) {
    return {e};
  }
}

std::string first_error_message(const std::string& text) {
  const auto e = errors_of(text);
  EXPECT_FALSE(e.empty()) << "the text loaded, but must not";
  return e.empty() ? "" : e.front().what();
}

TEST(PlanBounds, AGridStepTooSmallForItsMagnitudeIsRefused) {
  // 1e17 + 1 == 1e17 in double precision: the old loop never advanced.
  const auto e = first_error_message(std::string(kBoundsHead) +
                                     "main:\n  - measure: {poses: {grid: {x: {from: 1e17, to: "
                                     "1.0000000000001e17, step: 1}}}}\n");
  EXPECT_THAT(e, HasSubstr("p.yaml:4:"));
  EXPECT_THAT(e, HasSubstr("double precision"));
}

TEST(PlanBounds, AGridByStepEndsAtItsEndDespiteRoundOff) {
  const auto p = load_procedure_string(
      std::string(kBoundsHead) +
          "main:\n  - measure: {poses: {grid: {x: {from: 0, to: 0.3, step: 0.1}}}}\n",
      "p.yaml");
  const auto& g = std::get<GridPlan>(std::get<MeasureStep>(p.main[0].body).poses.kind);
  ASSERT_EQ(g.axes[0].values.size(), 4u);
  constexpr double kOneUlpish = 1e-15;                // 0 + 3 * 0.1 is 0.30000000000000004
  EXPECT_NEAR(g.axes[0].values[3], 0.3, kOneUlpish);  // from + 3 * step, not an accumulated sum
}

TEST(PlanBounds, AGridOverTheDefaultMaximumIsRefused) {
  const auto e =
      first_error_message(std::string(kBoundsHead) +
                          "main:\n  - measure: {poses: {grid: {x: {from: 0, to: 1, count: 1000}, "
                          "y: {from: 0, to: 1, count: 1000}}}}\n");
  EXPECT_THAT(e, HasSubstr("at most 100000 poses"));
}

TEST(PlanBounds, MaxPosesOverridesTheBoundForEveryPlanKind) {
  const std::string head = std::string(kBoundsHead) + "max_poses: 3\nmain:\n";
  EXPECT_THAT(
      first_error_message(head + "  - measure: {poses: {list: [[0,0,0,0],[1,0,0,0],[2,0,0,0],"
                                 "[3,0,0,0]]}}\n"),
      HasSubstr("at most 3 poses"));
  EXPECT_THAT(first_error_message(head + "  - measure: {poses: {grid: {x: [0, 1], y: [0, 1]}}}\n"),
              HasSubstr("at most 3 poses"));
  EXPECT_THAT(first_error_message(
                  head + "  - measure: {poses: {random: {count: 4, seed: 1, x: [0, 1]}}}\n"),
              HasSubstr("a pose count from 1 to 3"));
  EXPECT_TRUE(errors_of(head + "  - measure: {poses: {grid: {x: [0, 1, 2]}}}\n").empty());
  EXPECT_THAT(
      first_error_message(std::string(kBoundsHead) + "max_poses: 0\nmain:\n  - home: all\n"),
      HasSubstr("a pose bound from 1 to"));
}

TEST(PlanBounds, ACsvPlanOverTheBoundIsRefusedNamingTheLine) {
  const auto dir = std::filesystem::temp_directory_path() / "ypsrig_plan_bounds";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "poses.csv") << "x,z\n0,60\n1,60\n2,60\n";
  std::ofstream(dir / "p.yaml") << kBoundsHead
                                << "max_poses: 2\nmain:\n  - measure: {poses: {csv: "
                                   "poses.csv}}\n";
  const auto r = parse_procedure_file((dir / "p.yaml").string());
  ASSERT_FALSE(r.errors.empty());
  EXPECT_THAT(r.errors.front().what(), HasSubstr("poses.csv:4"));
  std::filesystem::remove_all(dir);
}

// How many field-of-view predictions a random plan of `count` poses makes
// before it fails, when `visible(k)` says whether the k-th draw (1-based) sees
// enough LEDs; the plan must fail.
std::size_t predictions_until_refused(std::size_t count,
                                      const std::function<bool(std::size_t)>& visible) {
  const auto p = load_procedure_string(
      std::string(kBoundsHead) + "main:\n  - measure: {poses: {random: {count: " +
          std::to_string(count) + ", seed: 3, inside: field_of_view, x: [0, 10]}}}\n",
      "p.yaml");
  StageEnvelope env = StageEnvelope::unlimited();
  std::size_t predictions = 0;
  env.visible_leds = [&](const StagePose&) { return visible(++predictions) ? 3 : 0; };
  EXPECT_THROW(expand(std::get<MeasureStep>(p.main[0].body).poses, env, 3), ConfigError);
  return predictions;
}

TEST(PlanBounds, AnUnsatisfiableRandomPlanFailsAfterABoundedNumberOfDraws) {
  // The old bound was 1000 * count = 10^8 predictions.
  EXPECT_EQ(predictions_until_refused(100000, [](std::size_t) { return false; }), kProbeDraws);
}

TEST(PlanBounds, ARarelySatisfiedRandomPlanStopsAtTheRateBound) {
  // One draw in 2000 is visible (the first too): past the probe, below the rate.
  EXPECT_EQ(predictions_until_refused(1000, [](std::size_t k) { return k % 2000 == 1; }),
            kRateDraws);
}

TEST(ProcedureOutputs, AreConfinedToTheRunsDirectory) {
  for (const char* bad : {"../../x.yaml", "/tmp/x.yaml", "sub/../../x.yaml", "''"}) {
    const auto e = first_error_message(
        std::string(kBoundsHead) +
        "main:\n  - calibrate: {poses: {list: [[0,0,60,0]]}, output: " + bad + "}\n");
    EXPECT_THAT(e, HasSubstr("inside the run's --out directory")) << bad;
  }
  EXPECT_TRUE(errors_of(std::string(kBoundsHead) +
                        "main:\n  - calibrate: {poses: {list: [[0,0,60,0]]}, output: "
                        "cal/unit.yaml}\n")
                  .empty());
}

TEST(ProcedureKeys, ADuplicatedLimitIsAnErrorNamingBothLines) {
  const auto e = first_error_message(std::string(kBoundsHead) +
                                     "main:\n  - measure:\n      poses: {list: [[0,0,60,0]]}\n"
                                     "      limits:\n        point_error_mm: {max: 3}\n"
                                     "        point_error_mm: {max: 30}\n");
  EXPECT_THAT(e, HasSubstr("p.yaml:8:9"));
  EXPECT_THAT(e, HasSubstr("also given at p.yaml:7:9"));
}

TEST(ProcedureKeys, AMistypedStepKindGetsADidYouMean) {
  const auto e = first_error_message(std::string(kBoundsHead) +
                                     "main:\n  - mesure: {poses: {list: [[0,0,60,0]]}}\n");
  EXPECT_THAT(e, HasSubstr("did you mean 'measure'?"));
}

TEST(ProcedureKeys, MistypedMeasurementsAndAxesGetADidYouMean) {
  EXPECT_THAT(first_error_message(std::string(kBoundsHead) +
                                  "main:\n  - measure: {poses: {list: [[0,0,60,0]]}, limits: "
                                  "{point_eror_mm: {max: 3}}}\n"),
              HasSubstr("did you mean 'point_error_mm'?"));
  EXPECT_THAT(first_error_message(std::string(kBoundsHead) +
                                  "main:\n  - measure: {poses: {grid: {yaw_dg: [0, 90]}}}\n"),
              HasSubstr("did you mean 'yaw_deg'?"));
}

TEST(ProcedureKeys, ARigFileGivenAsAProcedureSaysWhatItIs) {
  const std::string src = YPSRIG_SOURCE_DIR;
  const auto r = parse_procedure_file(src + "/fixtures/rigs/sim.yaml");
  ASSERT_FALSE(r.errors.empty());
  EXPECT_THAT(r.errors.front().what(), HasSubstr("this is a rig file, not a procedure file"));
}

}  // namespace
}  // namespace ypsrig::rig::procedure
