// The `track` step: its file form, its errors (file:line:column), the path
// the stage follows (sample_path), and the check of that path against the
// rig before anything moves.
#include <gtest/gtest.h>

#include <cmath>

#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/procedure/pose_plan.hpp"
#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::rig::procedure {
namespace {

constexpr const char* kTrackHead = "procedure: t\nversion: 1\nmain:\n";

std::string track(const std::string& path, const std::string& extra = "") {
  return std::string(kTrackHead) + "  - track:\n      name: tr\n      path: " + path + "\n" + extra +
         "      limits:\n        dynamic_position_error_mm: {max: 1}\n";
}

ParseResult parse(const std::string& text) {
  return parse_procedure(YamlNode::load_string(text, "p.yaml"));
}

const TrackStep& only_track(const ParseResult& r) {
  return std::get<TrackStep>(r.procedure.main.at(0).body);
}

TEST(TrackStep, ParsesALissajousPathWithItsDefaults) {
  const auto r = parse(track(
      "{lissajous: {center: {x: 0, z: 60}, amplitude: {x: 100, yaw_deg: 30}, "
      "frequency_hz: {x: 0.1, yaw_deg: 0.2}, duration_s: 8}}"));
  ASSERT_TRUE(r.errors.empty()) << r.errors.front().what();
  const TrackStep& t = only_track(r);
  EXPECT_EQ(t.path.kind, TrackPath::Kind::kLissajous);
  EXPECT_DOUBLE_EQ(t.path.center[AxisKind::kZ], 60);
  EXPECT_DOUBLE_EQ(t.path.amplitude[AxisKind::kYaw], solver::deg2rad(30));
  EXPECT_DOUBLE_EQ(t.path.frequency_hz[AxisKind::kYaw], 0.2);
  EXPECT_DOUBLE_EQ(t.path.duration_s, 8);
  EXPECT_DOUBLE_EQ(t.flash_rate_hz, 100);
  EXPECT_DOUBLE_EQ(t.settle_s, 1.0);
  ASSERT_EQ(t.measurements.size(), 1u);
  EXPECT_EQ(t.measurements[0].stat, Statistic::kRms) << "dynamic errors default to their RMS";
  EXPECT_STREQ(r.procedure.main.at(0).kind(), "track");
}

TEST(TrackStep, FilterSettingsAreOptionalAndChecked) {
  auto r = parse(track("{line: {from: {x: 0}, to: {x: 100}}}",
                       "      filter: {motion: cv, q_accel_mm2_s3: 5000, q_angular_rad2_s3: 0.02,\n"
                       "               gate_probability: 0.999, refine_leds: true}\n"));
  ASSERT_TRUE(r.errors.empty()) << r.errors.front().what();
  const TrackFilter& f = only_track(r).filter;
  EXPECT_EQ(f.constant_velocity, std::optional<bool>(true));
  EXPECT_EQ(f.q_accel_mm2_s3, std::optional<double>(5000));
  EXPECT_FALSE(f.q_jerk_mm2_s5) << "not given: the step's default";
  EXPECT_EQ(f.q_angular_rad2_s3, std::optional<double>(0.02));
  EXPECT_EQ(f.gate_probability, std::optional<double>(0.999));
  EXPECT_TRUE(f.refine_leds);
  r = parse(track("{line: {from: {x: 0}, to: {x: 100}}}", "      filter: {motion: kalman}\n"));
  ASSERT_FALSE(r.errors.empty());
  EXPECT_EQ(r.errors[0].where().line, 7);
  EXPECT_NE(std::string(r.errors[0].what()).find("'ca' (constant acceleration) or 'cv'"),
            std::string::npos)
      << r.errors[0].what();
  r = parse(track("{line: {from: {x: 0}, to: {x: 100}}}", "      filter: {gate_probability: 1}\n"));
  ASSERT_FALSE(r.errors.empty());
  EXPECT_NE(std::string(r.errors[0].what()).find("a probability in [0.5, 1)"), std::string::npos);
}

TEST(TrackStep, ErrorsNameTheLineAndColumn) {
  // Two path kinds at once.
  auto r = parse(track("{line: {from: {x: 0}, to: {x: 10}}, arc: {center: [0, 0]}}"));
  ASSERT_FALSE(r.errors.empty());
  EXPECT_EQ(r.errors[0].where().line, 6);
  EXPECT_NE(std::string(r.errors[0].what()).find("exactly one of 'line', 'arc', 'lissajous'"),
            std::string::npos)
      << r.errors[0].what();
  // A flash rate out of range names its value.
  r = parse(track("{line: {from: {x: 0}, to: {x: 100}}}", "      flash_rate_hz: 0\n"));
  ASSERT_FALSE(r.errors.empty());
  EXPECT_EQ(r.errors[0].where().line, 7);
  EXPECT_EQ(r.errors[0].where().column, 22);
  EXPECT_NE(std::string(r.errors[0].what()).find("flash rate in Hz from 1 to 10000"),
            std::string::npos)
      << r.errors[0].what();
  // A measurement that a track step does not produce.
  r = parse(std::string(kTrackHead) +
            "  - track:\n      path: {line: {from: {x: 0}, to: {x: 100}}}\n"
            "      limits:\n        point_error_mm: {max: 1}\n");
  ASSERT_FALSE(r.errors.empty());
  EXPECT_NE(std::string(r.errors[0].what()).find("a 'track' step produces"), std::string::npos)
      << r.errors[0].what();
  // A line too short to move along, and an unknown axis.
  r = parse(track("{line: {from: {x: 0}, to: {x: 0.5}}}"));
  ASSERT_FALSE(r.errors.empty());
  EXPECT_NE(std::string(r.errors[0].what()).find("at least 1 mm"), std::string::npos);
  r = parse(track(
      "{lissajous: {center: {x: 0}, amplitude: {x: 1}, frequency_hz: {q: 1}, duration_s: 1}}"));
  ASSERT_FALSE(r.errors.empty());
  EXPECT_EQ(r.errors[0].value(), "q");
}

// Positions of a sampled path against the path itself; the time scaling's
// ramps make the knot velocities continuous and zero at both ends.
TEST(TrackStep, SampledPathStartsAndEndsAtRestAndFollowsTheShape) {
  TrackPath p;
  p.kind = TrackPath::Kind::kArc;
  p.center_x = 10;
  p.center_y = -20;
  p.radius_mm = 100;
  p.z = 50;
  p.turns = 1;
  p.speed_mm_s = 80;
  p.yaw_rate_rad_s = 0.2;
  p.ramp_s = 0.5;
  const auto traj = sample_path(p);
  const double nominal = 2 * solver::kPi * 100 / 80;
  EXPECT_NEAR(traj.duration_s(), nominal + 0.5, 1e-12);
  ASSERT_GT(traj.knots.size(), 100u);
  for (AxisKind a : kAllAxes) {
    EXPECT_EQ(traj.knots.front().v[a], 0.0);
    EXPECT_EQ(traj.knots.back().v[a], 0.0);
  }
  double max_dv = 0;
  for (std::size_t k = 0; k < traj.knots.size(); ++k) {
    const auto& kn = traj.knots[k];
    // On the circle, at the path's height, everywhere.
    EXPECT_NEAR(std::hypot(kn.q[AxisKind::kX] - 10, kn.q[AxisKind::kY] + 20), 100, 1e-9);
    EXPECT_DOUBLE_EQ(kn.q[AxisKind::kZ], 50);
    // The speed never exceeds the path's.
    EXPECT_LE(std::hypot(kn.v[AxisKind::kX], kn.v[AxisKind::kY]), 80 * (1 + 1e-12));
    if (k > 0)
      for (AxisKind a : {AxisKind::kX, AxisKind::kY})
        max_dv = std::max(max_dv, std::abs(kn.v[a] - traj.knots[k - 1].v[a]));
  }
  // Full turn: back at the start.
  EXPECT_NEAR(traj.knots.back().q[AxisKind::kX], traj.knots.front().q[AxisKind::kX], 1e-9);
  // Continuous velocity: per 5 ms knot the change stays below the ramp's
  // peak acceleration (80 * pi / (2 * 0.5) = 251 mm/s^2) plus the circle's
  // centripetal 64 mm/s^2, times the knot spacing.
  EXPECT_LT(max_dv, (251.4 + 64) * kTrackKnotSeconds * 1.01);
  // Yaw ramps at the same time scaling: 0.2 rad/s over the nominal time.
  EXPECT_NEAR(traj.knots.back().q[AxisKind::kYaw], 0.2 * nominal, 1e-9);
}

TEST(TrackStep, APathLeavingTheSoftLimitsIsRefusedBeforeTheRun) {
  const Procedure p = load_procedure_string(
      track("{line: {from: {x: -100, z: 60}, to: {x: 250, z: 60}, speed_mm_s: 50}}"), "p.yaml");
  StageEnvelope env = StageEnvelope::unlimited();
  env.soft_limits[static_cast<std::size_t>(index_of(AxisKind::kX))] = std::pair{-200.0, 200.0};
  const auto errors = check_against_rig(p, env);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_NE(std::string(errors[0].what()).find("within the soft limits [-200, 200]"),
            std::string::npos)
      << errors[0].what();
  EXPECT_EQ(errors[0].where().line, 6) << "the path's line in the file";
}

}  // namespace
}  // namespace ypsrig::rig::procedure
