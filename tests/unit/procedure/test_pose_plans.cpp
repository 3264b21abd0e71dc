// Pose-plan expansion (list, grid, CSV, seeded random) and the rig checks
// (soft limits, visibility) that run before the stage moves.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/procedure/pose_plan.hpp"
#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::rig::procedure {
namespace {

// Degrees in files become radians; only round-off separates them.
constexpr double kAngleTol = 1e-12;

Procedure load(const std::string& main) {
  return load_procedure_string("procedure: t\nversion: 1\nrequires: {min_leds: 3}\nmain:\n" + main,
                               "p.yaml");
}

const PosePlan& plan_of(const Procedure& p, std::size_t i = 0) {
  return std::get<MeasureStep>(p.main.at(i).body).poses;
}

StageEnvelope box(double xy, double zlo, double zhi) {
  StageEnvelope e;
  e.soft_limits[0] = std::pair{-xy, xy};
  e.soft_limits[1] = std::pair{-xy, xy};
  e.soft_limits[2] = std::pair{zlo, zhi};
  e.soft_limits[3] = std::pair{-M_PI, M_PI};
  return e;
}

TEST(PosePlans, ListRowsFollowTheAxesAndDegreesBecomeRadians) {
  const auto p =
      load("  - measure: {poses: {axes: [z, yaw_deg], list: [[60, 90], {x: 5, z: 70}]}}\n");
  const auto poses = expand(plan_of(p), StageEnvelope::unlimited(), 3);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[0].target[AxisKind::kZ], 60);
  EXPECT_NEAR(poses[0].target[AxisKind::kYaw], M_PI / 2, kAngleTol);
  EXPECT_EQ(poses[1].target[AxisKind::kX], 5);
  EXPECT_EQ(poses[1].target[AxisKind::kZ], 70);
  EXPECT_EQ(poses[0].where.line, 5) << "each list pose keeps its own line";
}

TEST(PosePlans, GridIsTheProductWithTheFirstAxisSlowest) {
  const auto p =
      load("  - measure: {poses: {grid: {x: {from: -10, to: 10, count: 3}, yaw_deg: [0, 90]}}}\n");
  const auto poses = expand(plan_of(p), StageEnvelope::unlimited(), 3);
  ASSERT_EQ(poses.size(), 6u);
  const double xs[] = {-10, -10, 0, 0, 10, 10};
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(poses[i].target[AxisKind::kX], xs[i]) << i;
    EXPECT_NEAR(poses[i].target[AxisKind::kYaw], double(i % 2) * M_PI / 2, kAngleTol) << i;
  }
}

TEST(PosePlans, GridStepIncludesTheEnd) {
  const auto p = load("  - measure: {poses: {grid: {z: {from: 0, to: 10, step: 2.5}}}}\n");
  const auto poses = expand(plan_of(p), StageEnvelope::unlimited(), 3);
  ASSERT_EQ(poses.size(), 5u);
  EXPECT_EQ(poses.back().target[AxisKind::kZ], 10);
}

TEST(PosePlans, CsvPlanReadsAxisColumnsAndKeepsLines) {
  const auto dir = std::filesystem::temp_directory_path() / "ypsrig-plan-csv";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "poses.csv") << "note,z,yaw_deg\na,60,0\nb,80,45\n";
  std::ofstream(dir / "p.yaml") << "procedure: t\nversion: 1\nmain:\n"
                                   "  - measure: {poses: {csv: {file: poses.csv}}}\n";
  const auto p = load_procedure((dir / "p.yaml").string());
  const auto poses = expand(plan_of(p), StageEnvelope::unlimited(), 3);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[1].target[AxisKind::kZ], 80);
  EXPECT_NEAR(poses[1].target[AxisKind::kYaw], M_PI / 4, kAngleTol);
  EXPECT_EQ(poses[1].where.line, 3);
  std::filesystem::remove_all(dir);
}

TEST(PosePlans, RandomIsReproducibleAndInsideItsRanges) {
  const auto p = load(
      "  - measure: {poses: {random: {count: 50, seed: 7, x: [-50, 50], z: [0, 120]}}}\n"
      "  - measure: {poses: {random: {count: 50, seed: 8, x: [-50, 50], z: [0, 120]}}}\n");
  const auto env = box(30, 10, 200);  // clips x to [-30, 30] and z to [10, 120]
  const auto a = expand(plan_of(p, 0), env, 3);
  const auto b = expand(plan_of(p, 0), env, 3);
  const auto c = expand(plan_of(p, 1), env, 3);
  ASSERT_EQ(a.size(), 50u);
  bool differs = false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].target, b[i].target) << "same seed, same poses";
    differs |= !(a[i].target == c[i].target);
    EXPECT_GE(a[i].target[AxisKind::kX], -30);
    EXPECT_LE(a[i].target[AxisKind::kX], 30);
    EXPECT_GE(a[i].target[AxisKind::kZ], 10);
    EXPECT_LE(a[i].target[AxisKind::kZ], 120);
    EXPECT_EQ(a[i].target[AxisKind::kY], 0) << "axes without a range stay at 0";
  }
  EXPECT_TRUE(differs) << "another seed gives other poses";
}

TEST(PosePlans, RandomInsideFieldOfViewRejectsBlindPoses) {
  const auto p = load(
      "  - measure: {poses: {random: {count: 40, seed: 3, inside: field_of_view, x: [-100, "
      "100]}}}\n");
  auto env = box(100, 0, 100);
  env.visible_leds = [](const StagePose& t) { return t[AxisKind::kX] > 0 ? 4 : 1; };
  const auto poses = expand(plan_of(p), env, 3);
  ASSERT_EQ(poses.size(), 40u);
  for (const auto& q : poses) EXPECT_GT(q.target[AxisKind::kX], 0);
}

TEST(PosePlans, PoseOutsideSoftLimitsIsRefusedAtItsLine) {
  const auto p = load(
      "  - measure:\n"
      "      poses:\n"
      "        list:\n"
      "          - [0, 0, 60, 0]\n"
      "          - [0, 0, 260, 0]\n");
  const auto errors = check_against_rig(p, box(100, 0, 150));
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].where().line, 9) << errors[0].what();
  EXPECT_EQ(errors[0].where().column, 13) << errors[0].what();
  EXPECT_NE(std::string(errors[0].what()).find("soft limits [0, 150]"), std::string::npos)
      << errors[0].what();
}

TEST(PosePlans, AxisTheStageLacksMustStayZero) {
  const auto p = load("  - measure: {poses: {list: [{z: 60, roll_deg: 5}]}}\n");
  const auto errors = check_against_rig(p, box(100, 0, 150));
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_NE(std::string(errors[0].what()).find("roll_deg = 0"), std::string::npos)
      << errors[0].what();
}

TEST(PosePlans, PoseWithTooFewVisibleLedsIsRefused) {
  const auto p = load("  - measure: {poses: {list: [[0, 0, 60, 0], [90, 0, 60, 0]]}}\n");
  auto env = box(100, 0, 150);
  env.visible_leds = [](const StagePose& t) { return t[AxisKind::kX] > 50 ? 2 : 5; };
  const auto errors = check_against_rig(p, env);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].where().line, 5);
  EXPECT_EQ(errors[0].where().column, 45) << errors[0].what();
  EXPECT_NE(std::string(errors[0].what()).find("2 LEDs visible"), std::string::npos);
}

TEST(PosePlans, RandomRangeOutsideSoftLimitsIsAnError) {
  const auto p = load("  - measure: {poses: {random: {count: 5, seed: 1, z: [300, 400]}}}\n");
  const auto errors = check_against_rig(p, box(100, 0, 150));
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].where().line, 5);
}

TEST(PosePlans, NestedGroupsAreChecked) {
  const auto p = load(
      "  - retry: {limit: 1}\n"
      "    steps:\n"
      "      - measure: {poses: {list: [[500, 0, 60, 0]]}}\n");
  EXPECT_EQ(check_against_rig(p, box(100, 0, 150)).size(), 1u);
}

}  // namespace
}  // namespace ypsrig::rig::procedure
