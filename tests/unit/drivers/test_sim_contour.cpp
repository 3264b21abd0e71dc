// The simulated stage's contouring mode (Stage::follow): it follows a path
// of knots, refuses what a drive would refuse before moving, and the lines
// it renders while moving are drawn at mid-exposure, smeared by the motion.
#include <gtest/gtest.h>

#include <cmath>

#include "sim_test_world.hpp"
#include "ypsrig/drivers/sim/sim_devices.hpp"
#include "ypsrig/solver/line_peaks.hpp"

namespace ypsrig::drivers::sim {
namespace {

using namespace std::chrono_literals;

struct ContourRig {
  SimClock clock{0.0};
  SimWorld world;
  SimStage stage{world};
  SimLedBank leds{world};
  SimCcdArray ccd{world};
  explicit ContourRig(SimWorldConfig c = testing::test_world_config()) : world(std::move(c), clock) {
    for (Device* d : std::initializer_list<Device*>{&stage, &leds, &ccd}) {
      EXPECT_TRUE(d->configure());
      EXPECT_TRUE(d->activate());
    }
    EXPECT_TRUE(stage.home());
    EXPECT_TRUE(wait_until_settled(stage, clock, 60s));
    EXPECT_TRUE(stage.move_to(kStart));
    EXPECT_TRUE(wait_until_settled(stage, clock, 60s));
  }
  // Where every path here starts (commanded; the encoder is within the
  // in-position window of it).
  static inline const StagePose kStart = [] {
    StagePose p;
    p[AxisKind::kX] = -60;
    p[AxisKind::kZ] = 50;
    return p;
  }();
};

// x from `x0` at constant velocity v for `T` s, with a linear ramp of
// `ramp` s at each end (knots every 5 ms), other axes at rest where they are.
StageTrajectory ramped_line(const StagePose& start, double v, double T, double ramp) {
  StageTrajectory p;
  const double dt = 0.005;
  double x = start[AxisKind::kX];
  const int n = static_cast<int>(std::lround((T + 2 * ramp) / dt));
  for (int k = 0; k <= n; ++k) {
    const double t = k * dt;
    double vk = v;
    if (t < ramp) vk = v * t / ramp;
    if (t > T + ramp) vk = v * (T + 2 * ramp - t) / ramp;
    if (k == n) vk = 0;
    if (k > 0) x += 0.5 * (vk + p.knots.back().v[AxisKind::kX]) * dt;
    StageTrajectory::Knot kn{t, start, {}};
    kn.q[AxisKind::kX] = x;
    kn.v[AxisKind::kX] = vk;
    p.knots.push_back(kn);
  }
  return p;
}

// The encoder follows the knots (positions integrate the knot velocities,
// as the path's own positions do here) and settles at the end.
TEST(SimContour, FollowsTheKnotsAndSettlesAtTheEnd) {
  ContourRig rig;
  const StagePose start = ContourRig::kStart;
  const auto path = ramped_line(start, 40, 2.0, 0.2);
  const auto started = rig.stage.follow(path);
  ASSERT_TRUE(started) << started.error().describe();
  const Nanoseconds t0 = rig.clock.now();
  double worst = 0;
  for (std::size_t k = 0; k < path.knots.size(); k += 37) {
    rig.clock.advance(t0 + Nanoseconds(std::llround(path.knots[k].t_s * 1e9)) - rig.clock.now());
    const auto st = rig.stage.poll();
    ASSERT_TRUE(st);
    if (k + 1 < path.knots.size()) {
      EXPECT_EQ(st->motion, MotionState::kMoving);
    }
    worst = std::max(worst, std::abs(st->actual[AxisKind::kX] - path.knots[k].q[AxisKind::kX]));
  }
  // One encoder count (0.0005 mm) plus float round-off.
  EXPECT_LT(worst, 0.0006);
  const auto end = wait_until_settled(rig.stage, rig.clock, 5s, 1ms);
  ASSERT_TRUE(end) << end.error().describe();
  EXPECT_NEAR(end->actual[AxisKind::kX], path.knots.back().q[AxisKind::kX], 0.0006);
}

TEST(SimContour, RefusesWhatTheDrivesCannotDoBeforeMoving) {
  ContourRig rig;
  const StagePose start = ContourRig::kStart;
  const StagePose before = rig.stage.poll()->actual;
  const double vmax = testing::test_world_config().stage.dynamics[AxisKind::kX].max_velocity;
  // Faster than the axis: refused, naming the knot, the axis and the limit.
  auto r = rig.stage.follow(ramped_line(start, vmax * 1.5, 1.0, 0.5));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("velocity"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("exceeds the limit"), std::string::npos) << r.error().message;
  // A ramp too steep for the axis' acceleration.
  r = rig.stage.follow(ramped_line(start, vmax * 0.9, 1.0, 0.005));
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("acceleration"), std::string::npos) << r.error().message;
  // Not starting where the stage is.
  StagePose elsewhere = start;
  elsewhere[AxisKind::kX] += 5;
  r = rig.stage.follow(ramped_line(elsewhere, 10, 0.5, 0.2));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kState);
  // Leaving the soft limits (validate_trajectory names the knot).
  r = rig.stage.follow(ramped_line(start, 49, 10, 0.5));
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().where.find("soft limit x"), std::string::npos) << r.error().where;
  // None of them moved the stage.
  const auto st = rig.stage.poll();
  EXPECT_EQ(st->motion, MotionState::kIdle);
  EXPECT_DOUBLE_EQ(st->actual[AxisKind::kX], before[AxisKind::kX]);
}

// A line set exposed while the stage moves: the peak sits where the LED is
// seen at mid-exposure (not at the exposure's end). Four identical worlds
// (same seed): one moving, one following the same path to read the stage at
// mid-exposure and at the end, one still at each of those.
TEST(SimContour, LinesInMotionAreDrawnAtMidExposureAndSmeared) {
  constexpr auto kIntegration = Microseconds(8000);
  ContourRig moving, probe, still_mid, still_end;
  const StagePose start = ContourRig::kStart;
  const auto path = ramped_line(start, 45, 1.0, 0.2);
  const Nanoseconds cruise = 500ms;  // into the path, at 45 mm/s
  ASSERT_TRUE(moving.stage.follow(path));
  ASSERT_TRUE(probe.stage.follow(path));
  moving.clock.advance(cruise);
  ASSERT_TRUE(moving.leds.set_only(testing::kCentreLed));
  ASSERT_TRUE(moving.ccd.set_integration_time(kIntegration));
  const auto set = moving.ccd.capture(1s);
  ASSERT_TRUE(set) << set.error().describe();
  // Where the stage was at mid-exposure and at the exposure's end.
  probe.clock.advance(cruise + Nanoseconds(kIntegration) / 2);
  const StagePose at_mid = probe.stage.poll()->actual;
  probe.clock.advance(Nanoseconds(kIntegration) / 2);
  const StagePose at_end = probe.stage.poll()->actual;
  EXPECT_NEAR(at_end[AxisKind::kX] - at_mid[AxisKind::kX], 45 * 0.004, 0.002);

  std::vector<solver::PeakResult> seen[3];
  const LineSet* sets[3] = {&*set, nullptr, nullptr};
  LineSet still_sets[2];
  ContourRig* stills[2] = {&still_mid, &still_end};
  const StagePose targets[2] = {at_mid, at_end};
  for (int i = 0; i < 2; ++i) {
    ASSERT_TRUE(stills[i]->stage.move_to(targets[i]));
    ASSERT_TRUE(wait_until_settled(stills[i]->stage, stills[i]->clock, 10s, 1ms));
    ASSERT_TRUE(stills[i]->leds.set_only(testing::kCentreLed));
    ASSERT_TRUE(stills[i]->ccd.set_integration_time(kIntegration));
    auto s = stills[i]->ccd.capture(1s);
    ASSERT_TRUE(s);
    still_sets[i] = std::move(*s);
    sets[i + 1] = &still_sets[i];
  }
  solver::LineScratch scratch(moving.ccd.geometry());
  for (int i = 0; i < 3; ++i)
    for (std::size_t u = 0; u < sets[i]->lines.size(); ++u) {
      auto pk = solver::process_line(sets[i]->lines[u], moving.ccd.geometry(), {}, {}, scratch);
      ASSERT_TRUE(pk);
      ASSERT_EQ(pk->status, solver::PeakStatus::kOk) << "set " << i << " unit " << u;
      seen[i].push_back(*pk);
    }
  double largest_shift = 0;
  for (std::size_t u = 0; u < seen[0].size(); ++u) {
    // At mid-exposure: the same place within the peak finder's noise on
    // these bright lines (~0.02 px) and the still rig's 2 µm repeatability.
    EXPECT_NEAR(seen[0][u].u_px, seen[1][u].u_px, 0.05) << "unit " << u;
    largest_shift = std::max(largest_shift, std::abs(seen[2][u].u_px - seen[1][u].u_px));
  }
  // Half the smear away at the end (measured 0.40 px on units 1 and 2, 0 on
  // unit 0, whose line is across the motion): far beyond that noise. The
  // smear itself (~0.8 px on a 10.7 px wide line) is too small to see in the
  // width here; its shape is tested in tests/unit/solver (render moments).
  EXPECT_GT(largest_shift, 0.2);
}

}  // namespace
}  // namespace ypsrig::drivers::sim
