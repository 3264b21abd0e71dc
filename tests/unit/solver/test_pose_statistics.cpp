// ASTM E2919-style statistics of pose errors.
#include <gtest/gtest.h>

#include "ypsrig/solver/pose_statistics.hpp"

namespace ypsrig::solver {
namespace {

// Sums of a few doubles: round-off only.
constexpr double kTol = 1e-9;

TEST(Summarize, MeanSdMaxAndNearestRankP95) {
  std::vector<double> v;
  for (int i = 1; i <= 20; ++i) v.push_back(i);
  const auto s = summarize(v);
  EXPECT_EQ(s.n, 20);
  EXPECT_NEAR(s.mean, 10.5, kTol);
  EXPECT_NEAR(s.sd, std::sqrt(35.0), kTol) << "sample sd of 1..20";
  EXPECT_EQ(s.max, 20);
  EXPECT_EQ(s.p95, 19) << "rank ceil(0.95 * 20) = 19";
  EXPECT_EQ(summarize({}).n, 0);
}

Rigid pose_at(double x, double z, double yaw_rad) {
  return {rotation_from_vector(Vec3(0, 0, yaw_rad)), Vec3(x, 0, z)};
}

TEST(PoseErrorStatistics, BandsRelativeErrorsAndRepeatability) {
  std::vector<MeasuredPose> poses;
  // Two depth bands; every solved pose 0.1 mm off in x and 0.01 deg in yaw.
  for (int i = 0; i < 4; ++i) {
    const Rigid ref = pose_at(10.0 * i, i < 2 ? 20 : 120, 0.1 * i);
    const Rigid sol{ref.R * rotation_from_vector(Vec3(0, 0, deg2rad(0.01))),
                    ref.t + Vec3(0.1, 0, 0)};
    poses.push_back({ref, sol, i % 2});
  }
  const auto st = pose_error_statistics(poses, 50);
  EXPECT_NEAR(st.translation_mm.mean, 0.1, kTol);
  EXPECT_NEAR(st.translation_mm.sd, 0.0, kTol);
  constexpr double kDegTol = 1e-9;  // degrees from radians: round-off of the conversion
  EXPECT_NEAR(st.rotation_deg.max, 0.01, kDegTol);
  ASSERT_EQ(st.depth_bands.size(), 2u);
  EXPECT_EQ(st.depth_bands[0].z_from_mm, 0);
  EXPECT_EQ(st.depth_bands[1].z_from_mm, 100);
  EXPECT_EQ(st.depth_bands[1].translation_mm.n, 2);
  // A common offset does not change distances or relative angles.
  EXPECT_NEAR(st.relative_distance_mm.max, 0.0, kTol);
  EXPECT_NEAR(st.relative_angle_deg.max, 0.0, kDegTol);
  ASSERT_EQ(st.repeatability.size(), 2u) << "plan poses 0 and 1, twice each";
  EXPECT_NEAR(st.repeatability[0].position_sd_mm, std::hypot(10.0, 50.0), kTol)
      << "(x, z) = (0, 20) and (20, 120) mm about their mean";
}

}  // namespace
}  // namespace ypsrig::solver
