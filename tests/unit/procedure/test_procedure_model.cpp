// A complete procedure parses into the model the manual describes.
#include <gtest/gtest.h>

#include "ypsrig/rig/procedure/loader.hpp"

namespace ypsrig::rig::procedure {
namespace {

TEST(ProcedureModel, EveryStepKindAndOption) {
  const auto p = load_procedure_string(R"(procedure: full
version: 2.1
description: all of it
requires: {sensor: yps, min_leds: 4}
setup:
  - prompt: {text: Serial, pattern: "^YPS-[0-9]+$", into: serial}
  - home: [x, yaw]
    timeout_s: 60
main:
  - measure:
      name: acc
      poses: {list: [[0, 0, 60, 0]]}
      raw_lines: true
      limits:
        point_error_mm: {max: 3, marginal: 1}
        point_error_rms: {metric: point_error_mm, stat: rms, range: [0, 1.5]}
        leds_seen: {equals: 9, tolerance: 1}
  - calibrate: {name: cal, poses: {grid: {z: [0, 100]}}, model: dlt7, output: out.yaml,
                limits: {calibration_rms_px: {max: 0.1}}}
  - register: {poses: {grid: {yaw_deg: [0, 120, 240]}}, min_rotation_deg: 90}
  - name: grp
    retry: {limit: 2, delay_s: 0.5, on_exhausted: continue}
    steps:
      - wait: {seconds: 2}
      - check: {limits: {dark_level_counts: {max: 100}}}
teardown:
  - leds: off
)",
                                       "/tmp/p.yaml");
  EXPECT_EQ(p.name, "full");
  EXPECT_EQ(p.version, "2.1");
  EXPECT_EQ(p.requires_.min_leds, 4);
  ASSERT_EQ(p.setup.size(), 2u);
  EXPECT_EQ(std::get<PromptStep>(p.setup[0].body).into, "serial");
  EXPECT_EQ(std::get<HomeStep>(p.setup[1].body).axes,
            (std::vector<AxisKind>{AxisKind::kX, AxisKind::kYaw}));
  EXPECT_EQ(p.setup[1].timeout, std::chrono::milliseconds(60000));
  EXPECT_EQ(p.setup[1].name, "setup[1]") << "default names are the step's path";

  const auto& m = std::get<MeasureStep>(p.main[0].body);
  EXPECT_EQ(p.main[0].name, "acc");
  EXPECT_TRUE(m.keep_raw_lines);
  ASSERT_EQ(m.measurements.size(), 3u);
  EXPECT_EQ(m.measurements[1].name, "point_error_rms");
  EXPECT_EQ(m.measurements[1].metric, "point_error_mm");
  EXPECT_EQ(m.measurements[1].stat, Statistic::kRms);
  EXPECT_EQ(m.measurements[1].limits.max, 1.5);
  EXPECT_EQ(m.measurements[2].stat, Statistic::kMin) << "leds_seen reduces by min by default";
  EXPECT_EQ(m.measurements[2].limits.tolerance, 1);

  const auto& c = std::get<CalibrateStep>(p.main[1].body);
  EXPECT_EQ(c.model, CalibrationModel::kDlt7);
  EXPECT_EQ(c.output, "out.yaml") << "kept as written: resolved against the run's output directory";
  EXPECT_EQ(std::get<RegisterStep>(p.main[2].body).min_rotation_deg, 90);

  const auto& g = p.main[3];
  ASSERT_TRUE(g.retry.has_value());
  EXPECT_EQ(g.retry->limit, 2);
  EXPECT_EQ(g.retry->delay, std::chrono::milliseconds(500));
  EXPECT_EQ(g.retry->on_exhausted, OnExhausted::kContinue);
  const auto& kids = std::get<GroupStep>(g.body).steps;
  ASSERT_EQ(kids.size(), 2u);
  EXPECT_EQ(std::get<WaitStep>(kids[0].body).duration, std::chrono::milliseconds(2000));
  EXPECT_EQ(kids[1].name, "main[3].steps[1]") << "default names follow the YAML path";
  EXPECT_STREQ(p.teardown[0].kind(), "leds");
}

}  // namespace
}  // namespace ypsrig::rig::procedure
