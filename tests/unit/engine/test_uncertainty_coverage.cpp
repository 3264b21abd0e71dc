// Coverage of the per-pose expanded uncertainty where the truth is known:
// on the simulated rigs (fixtures/rigs/sim.yaml and sim-tilt.yaml, their
// declared `uncertainty` terms), measured with the sensor as built, every
// measured pose error is measurement error — image noise, the simulated
// stage's kinematic errors the sequencer does not model, the registration of
// X and Y. The share of poses whose error lies within U must be ~95 %.
// (bench/bench_uncertainty runs the same over 2000 poses.)
#include <gtest/gtest.h>

#include "coverage_util.hpp"
#include "support/paths.hpp"

namespace ypsrig::rig::engine {
namespace {

using testing::Coverage;
using ypsrig::test::kSourceDir;

// 800 poses (the issue asks >= 400); the share's sampling sd is then
// sqrt(0.95 * 0.05 / 800) = 0.77 %, and the band below is the issue's.
constexpr int kPoses = 800;
constexpr int kSeed = 2919;
constexpr double kMinCoverage = 0.93;
constexpr double kMaxCoverage = 0.97;

void expect_coverage(const Coverage& c) {
  ASSERT_GE(c.poses, kPoses * 9 / 10) << "most poses solved";
  ::testing::Test::RecordProperty("position_coverage", std::to_string(c.position()));
  ::testing::Test::RecordProperty("attitude_coverage", std::to_string(c.attitude()));
  EXPECT_GE(c.position(), kMinCoverage);
  EXPECT_LE(c.position(), kMaxCoverage);
  EXPECT_GE(c.attitude(), kMinCoverage);
  EXPECT_LE(c.attitude(), kMaxCoverage);
}

TEST(UncertaintyCoverage, SimRigPositionAndAttitudeWithin93To97Percent) {
  expect_coverage(testing::measure_coverage(kSourceDir, "sim.yaml", "", kPoses, kSeed));
}

TEST(UncertaintyCoverage, TiltedSimRigPositionAndAttitudeWithin93To97Percent) {
  expect_coverage(testing::measure_coverage(kSourceDir, "sim-tilt.yaml", ", pitch_deg: [-10, 10]",
                                            kPoses, kSeed));
}

}  // namespace
}  // namespace ypsrig::rig::engine
