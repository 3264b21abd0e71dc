// The simulated world behaves like the rig it stands for: trapezoidal
// motion, settle ringing, encoder quantisation, a repeatability error per
// move, geometry errors the stage does not report, LED faults, stray light,
// reflections, ambient light — and the same seed gives the same lines.
#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "sim_test_world.hpp"
#include "ypsrig/drivers/sim/sim_devices.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/rig_factory.hpp"
#include "ypsrig/solver/line_peaks.hpp"

namespace ypsrig::drivers::sim {
namespace {

using namespace std::chrono_literals;
using solver::Vec3;
using testing::kCentreLed;

struct Rig {
  SimClock clock{0.0};
  SimWorld world;
  SimStage stage{world};
  SimLedBank leds{world};
  SimCcdArray ccd{world};
  explicit Rig(SimWorldConfig c = testing::test_world_config()) : world(std::move(c), clock) {}

  void bring_up() {
    for (Device* d : std::initializer_list<Device*>{&stage, &leds, &ccd}) {
      ASSERT_TRUE(d->configure());
      ASSERT_TRUE(d->activate());
    }
    ASSERT_TRUE(stage.home());
    ASSERT_TRUE(wait_until_settled(stage, clock, 60s));
  }
  StageStatus settle() {
    auto st = wait_until_settled(stage, clock, 60s, 1ms);
    EXPECT_TRUE(st) << st.error().describe();
    return st ? *st : StageStatus{};
  }
  const AxisStatus& axis(const StageStatus& st, AxisKind a) {
    for (const auto& s : st.axes)
      if (s.axis == a) return s;
    throw std::logic_error("no such axis");
  }
  solver::PeakResult peak(const LineSet& s, std::size_t unit) {
    solver::LineScratch scratch(ccd.geometry());
    auto r = solver::process_line(s.lines[unit], ccd.geometry(), {}, {}, scratch);
    EXPECT_TRUE(r);
    return r ? *r : solver::PeakResult{};
  }
  LineSet capture() {
    auto r = ccd.capture(1s);
    EXPECT_TRUE(r) << r.error().describe();
    return r ? *r : LineSet{};
  }
};

// Mean light over the effective pixels, ADU, as a fall of the raw counts.
// Not referenced to the shielded elements: their mean of 12 carries ~30 ADU
// of read noise, the mean of 3648 pixels ~2 ADU.
double mean_light(const std::vector<std::uint16_t>& raw, const solver::CcdGeometry& g) {
  double sum = 0;
  for (int j = 0; j < g.effective_pixels; ++j) sum += raw[g.leading_elements + j];
  return 60000.0 - sum / g.effective_pixels;  // the board's dark level
}

// ---- stage ------------------------------------------------------------------

// x: v = 50 mm/s, a = 250 mm/s^2 (AxisDynamics defaults): 200 mm take
// 200/50 + 50/250 = 4.2 s.
constexpr double kProfileS = 4.2;

TEST(SimStageMotion, TrapezoidCruisesAtMaxVelocityAndEndsOnTime) {
  Rig r;
  r.bring_up();
  StagePose target;
  target[AxisKind::kX] = 200;
  ASSERT_TRUE(r.stage.move_to(target));
  r.clock.advance(2000ms);
  const double x1 = r.axis(*r.stage.poll(), AxisKind::kX).position;
  r.clock.advance(100ms);
  const double x2 = r.axis(*r.stage.poll(), AxisKind::kX).position;
  // Two encoder readings 0.1 s apart: quantisation (0.5 um) limits the speed to +-0.01 mm/s.
  constexpr double kSpeedTol = 0.01;  // mm/s
  EXPECT_NEAR((x2 - x1) / 0.1, 50.0, kSpeedTol);
  r.clock.advance(1950ms);  // 4.05 s
  EXPECT_TRUE(r.axis(*r.stage.poll(), AxisKind::kX).moving);
  r.clock.advance(200ms);  // 4.25 s
  EXPECT_FALSE(r.axis(*r.stage.poll(), AxisKind::kX).moving) << "profile ends at " << kProfileS;
}

TEST(SimStageMotion, RingsAfterTheProfileThenSettlesIntoTheWindow) {
  Rig r;
  r.bring_up();
  StagePose target;
  target[AxisKind::kX] = 200;
  ASSERT_TRUE(r.stage.move_to(target));
  const AxisDynamics& d = r.world.config().stage.dynamics[AxisKind::kX];
  // Ringing amplitude 0.02 mm, 12 Hz, decay 40 ms: 20 ms after the profile the
  // carriage is still ~0.012 mm off; the envelope enters the 2 um window
  // after 40 ms * ln(10) = 92 ms, plus the 20 ms settle time.
  r.clock.advance(4220ms);
  StageStatus st = *r.stage.poll();
  EXPECT_FALSE(r.axis(st, AxisKind::kX).in_position);
  EXPECT_GT(std::abs(st.actual[AxisKind::kX] - 200), d.in_position_window) << "no ringing";
  EXPECT_NE(st.motion, MotionState::kIdle);
  r.clock.advance(80ms);  // 4.30 s: inside the window, settle time not over
  EXPECT_FALSE(r.axis(*r.stage.poll(), AxisKind::kX).in_position);
  r.clock.advance(30ms);  // 4.33 s > 4.312 s
  st = *r.stage.poll();
  EXPECT_TRUE(r.axis(st, AxisKind::kX).in_position);
  EXPECT_LE(std::abs(st.actual[AxisKind::kX] - 200), d.in_position_window + d.encoder_resolution);
}

TEST(SimStageMotion, EncoderReadingsAreQuantised) {
  Rig r;
  r.bring_up();
  StagePose target{37.1234567, -12.3456789, 55.55555, 0.7654321, 0, 0};
  ASSERT_TRUE(r.stage.move_to(target));
  for (int k = 0; k < 30; ++k) {
    r.clock.advance(37ms);
    const StageStatus st = *r.stage.poll();
    for (const auto& a : st.axes) {
      const double res = r.world.config().stage.dynamics[a.axis].encoder_resolution;
      const double counts = a.position / res;
      constexpr double kCountTol = 1e-6;  // counts: a position / resolution round-off, no more
      EXPECT_NEAR(counts, std::round(counts), kCountTol) << to_string(a.axis) << " " << a.position;
    }
  }
}

TEST(SimStageMotion, RepeatabilityErrorIsDrawnPerMoveWithItsSigma) {
  Rig r;
  r.bring_up();
  const double sigma = r.world.config().stage.dynamics[AxisKind::kX].repeatability_sigma;
  constexpr int kMoves = 60;
  // 60 draws: the sample standard deviation has ~9 % standard error; +-40 %
  // is more than 4 of them. The mean has sigma/sqrt(60); 4 of those allowed.
  constexpr double kSigmaBand = 0.4;
  double sum = 0, sum2 = 0;
  for (int k = 0; k < kMoves; ++k) {
    StagePose target;
    target[AxisKind::kX] = (k % 2) ? 20.0 : 0.0;
    ASSERT_TRUE(r.stage.move_to(target));
    const StageStatus st = r.settle();
    const double d = r.world.true_axis_positions()[AxisKind::kX] - st.actual[AxisKind::kX];
    sum += d;
    sum2 += d * d;
  }
  const double mean = sum / kMoves;
  const double sd = std::sqrt(sum2 / kMoves - mean * mean);
  EXPECT_NEAR(sd, sigma, kSigmaBand * sigma);
  EXPECT_LT(std::abs(mean), 4 * sigma / std::sqrt(double(kMoves)));
}

TEST(SimStageMotion, WhatTheStageReportsIsCloseToButNotWhereTheSensorIs) {
  Rig r;
  r.bring_up();
  StagePose target{150, -120, 90, 1.0, 0, 0};
  ASSERT_TRUE(r.stage.move_to(target));
  const StageStatus st = r.settle();
  const auto& c = r.world.config();
  const solver::Rigid believed =
      c.T_world_base * nominal_T_base_flange(st.actual) * c.T_flange_body;
  const solver::Rigid truth = r.world.true_T_world_body();
  const double dp = (believed.t - truth.t).norm();
  // The test world's errors: 100 ppm of scale on x (15 um), 0.2 mrad of z
  // tilt (18 um), a 58 um yaw pivot offset, ~2 um repeatability.
  EXPECT_GT(dp, 0.005) << "the truth equals the report: no errors simulated";
  EXPECT_LT(dp, 0.2) << "errors far larger than the configured ones";
}

TEST(SimStageMotion, StallFreezesTheAxisAndRaisesAnAlarmAfterTheDetectTime) {
  Rig r;
  r.bring_up();
  StagePose target;
  target[AxisKind::kX] = 100;
  ASSERT_TRUE(r.stage.move_to(target));
  r.clock.advance(500ms);
  r.world.inject_stall(AxisKind::kX);
  const double frozen = r.axis(*r.stage.poll(), AxisKind::kX).position;
  r.clock.advance(290ms);  // detect time 300 ms
  StageStatus st = *r.stage.poll();
  EXPECT_EQ(r.axis(st, AxisKind::kX).alarm_code, 0u);
  EXPECT_TRUE(r.axis(st, AxisKind::kX).moving) << "the drive still tries";
  EXPECT_EQ(r.axis(st, AxisKind::kX).position, frozen);
  r.clock.advance(20ms);
  st = *r.stage.poll();
  EXPECT_EQ(r.axis(st, AxisKind::kX).alarm_code, kAlarmStall);
  EXPECT_EQ(st.motion, MotionState::kAlarm);
  auto reset = r.stage.reset_alarm();
  ASSERT_FALSE(reset) << "reset while the axis is still blocked";
  EXPECT_EQ(reset.error().code, ErrorCode::kDevice);
  r.world.clear_faults();
  EXPECT_TRUE(r.stage.reset_alarm());
}

TEST(SimStageMotion, OverTravelStopsAtTheHardwareLimitWithAnAlarm) {
  Rig r;
  r.bring_up();
  StagePose target;
  target[AxisKind::kX] = 250;  // beyond the soft limit (SimStage refuses) and the 220 mm travel
  EXPECT_EQ(r.stage.move_to(target).error().code, ErrorCode::kInvalidArgument);
  ASSERT_TRUE(r.world.stage_move(target));  // the drive itself takes it
  r.clock.advance(10s);
  const StageStatus st = *r.stage.poll();
  EXPECT_EQ(r.axis(st, AxisKind::kX).alarm_code, kAlarmOverTravel);
  constexpr double kStopTol = 0.05;  // mm: the in-position window and encoder steps at the stop
  EXPECT_NEAR(st.actual[AxisKind::kX], 220, kStopTol) << "stopped at the travel limit";
}

// ---- LEDs and lines ---------------------------------------------------------

TEST(SimLines, LineImageLandsWhereTheAsBuiltUnitSeesTheTrueLed) {
  Rig r;
  r.bring_up();
  StagePose target{60, -40, 80, 0.3, 0, 0};
  ASSERT_TRUE(r.stage.move_to(target));
  r.settle();
  ASSERT_TRUE(r.leds.set_only(kCentreLed));
  const LineSet s = r.capture();
  const auto& c = r.world.config();
  const Vec3 p = r.world.true_led_in_body(kCentreLed);
  const solver::Sensor nominal = solver::paper_prototype_sensor();
  double worst_nominal = 0;
  for (std::size_t u = 0; u < 3; ++u) {
    const auto pk = r.peak(s, u);
    ASSERT_EQ(pk.status, solver::PeakStatus::kOk) << solver::to_string(pk.status);
    const double u_true = c.sensor_as_built.ccd.u_from_y(*c.sensor_as_built.reading_mm(u, p));
    // A bright line at SNR > 100 is found to ~0.05 px; 0.3 px is a geometry error.
    constexpr double kPeakTol = 0.3;  // px
    EXPECT_NEAR(pk.u_px, u_true, kPeakTol) << "unit " << u + 1;
    worst_nominal = std::max(worst_nominal,
                             std::abs(pk.u_px - nominal.ccd.u_from_y(*nominal.reading_mm(u, p))));
  }
  EXPECT_GT(worst_nominal, 1.0) << "the as-built sensor is indistinguishable from the nominal one";
}

TEST(SimLines, CaptureTakesIntegrationPlusReadoutOfSimulatedTime) {
  Rig r;
  r.bring_up();
  ASSERT_TRUE(r.ccd.set_integration_time(3ms));
  const Nanoseconds t0 = r.clock.now();
  const LineSet s = r.capture();
  // Readout of 3694 elements at fM = 2 MHz: 4 * 3694 / 2e6 s = 7.388 ms.
  EXPECT_EQ(r.clock.now() - t0, 3ms + 7388us);
  EXPECT_EQ(s.timestamp - t0, 3ms);
}

TEST(SimLines, DeadLedLeavesNoLineImage) {
  Rig r;
  r.bring_up();
  r.world.set_led_fault(kCentreLed, {LedFaultKind::kDead, 0, 0});
  ASSERT_TRUE(r.leds.set_only(kCentreLed));
  EXPECT_TRUE((*r.leds.read_states())[kCentreLed]) << "a dead LED still reads back on";
  const LineSet s = r.capture();
  for (std::size_t u = 0; u < 3; ++u)
    EXPECT_EQ(r.peak(s, u).status, solver::PeakStatus::kNone) << "unit " << u + 1;
}

TEST(SimLines, WeakLedEmitsItsFraction) {
  Rig r;
  r.bring_up();
  ASSERT_TRUE(r.leds.set_only(kCentreLed));
  const auto full = r.peak(r.capture(), 0);
  r.world.set_led_fault(kCentreLed, {LedFaultKind::kWeak, 0.25, 0});
  const auto weak = r.peak(r.capture(), 0);
  ASSERT_EQ(full.status, solver::PeakStatus::kOk);
  // Amplitudes at SNR ~100 carry ~1 % noise; 0.03 covers it and the fit.
  constexpr double kRatioTol = 0.03;
  EXPECT_NEAR(weak.amplitude / full.amplitude, 0.25, kRatioTol);
}

TEST(SimLines, FlickeringLedIsSometimesDark) {
  Rig r;
  r.bring_up();
  r.world.set_led_fault(kCentreLed, {LedFaultKind::kFlickering, 0, 0.5});
  ASSERT_TRUE(r.leds.set_only(kCentreLed));
  int dark = 0, lit = 0;
  for (int k = 0; k < 20; ++k) {
    const auto pk = r.peak(r.capture(), 0);
    (pk.status == solver::PeakStatus::kNone ? dark : lit)++;
  }
  // 20 draws at p = 0.5: all one way has probability 2e-6 (and the seed is fixed).
  EXPECT_GT(dark, 0);
  EXPECT_GT(lit, 0);
}

TEST(SimLines, StrayLightRaisesOnlyItsUnit) {
  Rig r;
  r.bring_up();
  const auto& g = r.ccd.geometry();
  const LineSet before = r.capture();
  r.world.add_stray_light({1, 1800, 300, 2e5});
  const LineSet after = r.capture();
  // 2e5 e/px/s * 5 ms over a Gaussian of sigma 300 px: 1000 e peak, mean over
  // 3648 px = 1000 * 300 * sqrt(2 pi) / 3648 = 206 e = 343 ADU.
  const double expected_adu = 1000 * 300 * std::sqrt(2 * solver::kPi) / 3648 / 0.6;
  constexpr double kRelativeLightTol = 0.05;  // of the expected rise: noise and the tails' clipping
  EXPECT_NEAR(mean_light(after.lines[1], g) - mean_light(before.lines[1], g), expected_adu,
              kRelativeLightTol * expected_adu);
  // Read noise 100 ADU / sqrt(3648 px): 2 ADU per mean; 10 ADU = 5 sigma.
  constexpr double kUnchangedTol = 10;  // ADU
  for (std::size_t u : {0u, 2u})
    EXPECT_NEAR(mean_light(after.lines[u], g), mean_light(before.lines[u], g), kUnchangedTol) << u;
}

TEST(SimLines, AmbientLightRaisesTheBackground) {
  Rig r;
  r.bring_up();
  const auto& g = r.ccd.geometry();
  const double before = mean_light(r.capture().lines[0], g);
  r.world.set_ambient(2e5 + r.world.config().optics.ambient_e_per_px_per_s);
  const double after = mean_light(r.capture().lines[0], g);
  const double expected_adu = 2e5 * 0.005 / 0.6;  // e/px/s * s / (e/ADU)
  constexpr double kRelativeAmbientTol = 0.05;    // of the expected rise: shot and read noise
  EXPECT_NEAR(after - before, expected_adu, kRelativeAmbientTol * expected_adu);
}

TEST(SimLines, MirrorReflectionAddsAGhostPeak) {
  Rig r;
  r.bring_up();
  ASSERT_TRUE(r.leds.set_only(kCentreLed));
  EXPECT_EQ(r.peak(r.capture(), 0).n_candidates, 1);
  // A vertical mirror at world x = 150: the ghost of (0, 0, 2000) sits at x = 300.
  r.world.add_reflection({kCentreLed, Vec3(150, 0, 0), Vec3::UnitX(), 0.5});
  const auto pk = r.peak(r.capture(), 1);  // unit 2 measures along (-0.87, -0.5): sees x
  EXPECT_GE(pk.n_candidates, 2);
  EXPECT_EQ(pk.status, solver::PeakStatus::kMultiple);
  r.world.clear_faults();
  EXPECT_EQ(r.peak(r.capture(), 1).n_candidates, 1) << "clear_faults removes reflections";
}

// ---- determinism ------------------------------------------------------------

std::vector<LineSet> scripted_session(std::uint64_t seed) {
  Rig r(testing::test_world_config(seed));
  r.bring_up();
  std::vector<LineSet> out;
  StagePose target{80, 30, 60, -0.4, 0, 0};
  EXPECT_TRUE(r.stage.move_to(target));
  r.settle();
  out.push_back(r.capture());
  for (std::size_t k : {0u, 4u, 8u}) {
    EXPECT_TRUE(r.leds.set_only(k));
    out.push_back(r.capture());
  }
  return out;
}

TEST(SimDeterminism, SameSeedGivesBitIdenticalLines) {
  const auto a = scripted_session(11);
  const auto b = scripted_session(11);
  const auto c = scripted_session(12);
  ASSERT_EQ(a.size(), b.size());
  bool any_difference_with_other_seed = false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].lines, b[k].lines) << "set " << k;
    EXPECT_EQ(a[k].timestamp, b[k].timestamp);
    any_difference_with_other_seed = any_difference_with_other_seed || a[k].lines != c[k].lines;
  }
  EXPECT_TRUE(any_difference_with_other_seed) << "the seed does not reach the noise";
}

TEST(SimDeterminism, SimRigFileGivesBitIdenticalLines) {
  const auto rig = rig::load_rig_file(std::string(YPSRIG_SOURCE_DIR) + "/fixtures/rigs/sim.yaml");
  const auto session = [&] {
    rig::RigDevices d = rig::build_rig(rig);
    for (Device* dev : std::initializer_list<Device*>{d.stage.get(), d.leds.get(), d.ccd.get()}) {
      EXPECT_TRUE(dev->configure());
      EXPECT_TRUE(dev->activate());
    }
    EXPECT_TRUE(d.stage->home());
    EXPECT_TRUE(wait_until_settled(*d.stage, *d.clock, 60s));
    EXPECT_TRUE(d.stage->move_to({100, -50, 120, 0.8, 0, 0}));
    EXPECT_TRUE(wait_until_settled(*d.stage, *d.clock, 60s));
    std::vector<std::vector<std::uint16_t>> lines;
    for (std::size_t k : {6u, 12u}) {
      EXPECT_TRUE(d.leds->set_only(k));
      auto s = d.ccd->capture(1s);
      EXPECT_TRUE(s);
      if (s) lines.insert(lines.end(), s->lines.begin(), s->lines.end());
    }
    return lines;
  };
  EXPECT_EQ(session(), session());
}

// ---- clock and threads ------------------------------------------------------

TEST(SimClockTest, InstantClockAdvancesOnlyWhenWaitedOn) {
  SimClock c(0.0);
  EXPECT_EQ(c.now(), Nanoseconds(0));
  c.sleep_for(1500ms);
  c.advance(250ms);
  c.sleep_for(-5ms);  // no effect
  EXPECT_EQ(c.now(), 1750ms);
}

TEST(SimClockTest, SteadyClockIsMonotonic) {
  SteadyClock c;
  const Nanoseconds a = c.now();
  c.sleep_for(1ms);
  EXPECT_GE(c.now() - a, 1ms);
}

// Two threads on one world (as the Modbus server and the USB emulator would
// be). Bounded: 40 iterations each; run under -DYPSRIG_SANITIZE=thread to
// check the locking.
TEST(SimWorldThreads, StageAndCcdThreadsShareOneWorld) {
  SimClock clock(0.0);
  SimWorld world(testing::test_world_config(), clock);
  world.stage_enable(true);
  ASSERT_TRUE(world.stage_home());
  std::thread stage_thread([&] {
    for (int k = 0; k < 40; ++k) {
      (void)world.stage_status();
      if (k % 10 == 0) world.stage_stop();
      clock.advance(5ms);
    }
  });
  std::thread ccd_thread([&] {
    for (int k = 0; k < 40; ++k) {
      world.set_led(k % world.led_count(), k % 2 == 0);
      const RenderedLines r = world.render_lines(1ms);
      ASSERT_EQ(r.lines.size(), 3u);
    }
  });
  stage_thread.join();
  ccd_thread.join();
  EXPECT_EQ(clock.now(), 200ms);
}

}  // namespace
}  // namespace ypsrig::drivers::sim
