// Pose order of a step on the simulated rig (fixtures/rigs/sim.yaml): the
// shortest-travel order visits the same poses as the drawn one in less
// station time, the time model predicts the sim's clock, and the printed
// lower bound is below what was achieved.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/rig_factory.hpp"

namespace ypsrig::rig::engine {
namespace {

// wait_until_settled polls every 10 ms: a move is seen done up to one poll late.
constexpr double kPollS = 0.010;
// Sums of a few dozen clock readings in ns, converted to s.
constexpr double kClockRoundingS = 1e-6;

std::string procedure_text(const char* order) {
  return std::string(
             "procedure: order\nversion: 1\nsetup:\n  - {name: home, home: all}\nmain:\n"
             "  - measure:\n      name: m\n      order: ") +
         order +
         "\n      poses: {random: {count: 10, seed: 7, inside: field_of_view, x: [-200, 200], "
         "y: [-200, 200], z: [0, 180], yaw_deg: [-170, 170]}}\n"
         "      limits: {point_error_mm: {max: 3.0}, valid_poses: {equals: 10}}\n";
}

struct Outcome {
  RunReport report;
  StepTiming timing;
  std::vector<StagePose> visited;
};

Outcome run(const char* order) {
  const auto desc = load_rig_file(std::string(YPSRIG_SOURCE_DIR) + "/fixtures/rigs/sim.yaml");
  auto devices = build_rig(desc);
  RigModel model;
  model.sensor = desc.world->sensor_as_built;
  for (const auto& l : desc.leds.leds) model.leds_world_mm.push_back(l.position_world_mm);
  model.T_flange_body = desc.world->T_flange_body;
  model.T_world_base = desc.world->T_world_base;
  model.motion = stage_motion(desc);
  model.readout = line_set_readout(desc, devices);
  Outcome out;
  PathOptions opt;
  opt.on_step_timing = [&](const StepTiming& t) { out.timing = t; };
  HardwareExecutor exec({*devices.stage, *devices.leds, *devices.ccd, *devices.clock}, model, opt);
  EXPECT_TRUE(exec.bring_up());
  const auto proc = procedure::load_procedure_string(procedure_text(order), "order.yaml");
  RunControl control;
  SequencerOptions so;
  so.on_pose = [&](const std::string&, std::int64_t, std::int64_t) {
    out.visited.push_back(devices.stage->poll()->actual);
  };
  Sequencer seq(proc, exec, *devices.clock, control);
  out.report = seq.run(so);
  return out;
}

// The nearest drawn pose of each visited one (actual positions are within
// the in-position window of the target).
std::vector<std::size_t> drawn_indices(const std::vector<StagePose>& visited,
                                       const std::vector<StagePose>& drawn) {
  std::vector<std::size_t> idx;
  for (const auto& v : visited) {
    std::size_t best = 0;
    double best_d = 1e300;
    for (std::size_t k = 0; k < drawn.size(); ++k) {
      double d = 0;
      for (AxisKind a : kAllAxes) d += std::abs(v[a] - drawn[k][a]);
      if (d < best_d) {
        best_d = d;
        best = k;
      }
    }
    idx.push_back(best);
  }
  return idx;
}

TEST(PoseOrder, ShortestTravelVisitsTheSamePosesFasterWithinTheBound) {
  const Outcome written = run("as-written");
  const Outcome shortest = run("shortest");
  ASSERT_EQ(written.report.outcome, journal::Outcome::kPass) << written.report.message;
  ASSERT_EQ(shortest.report.outcome, journal::Outcome::kPass) << shortest.report.message;
  ASSERT_EQ(written.visited.size(), 10u);
  ASSERT_EQ(shortest.visited.size(), 10u);

  // The same poses: as written in drawn order, the shortest a permutation of it.
  const auto order_w = drawn_indices(written.visited, written.visited);
  auto order_s = drawn_indices(shortest.visited, written.visited);
  for (std::size_t k = 0; k < order_w.size(); ++k) EXPECT_EQ(order_w[k], k);
  EXPECT_NE(order_s, order_w) << "the drawn order is not the shortest here";
  std::sort(order_s.begin(), order_s.end());
  EXPECT_EQ(order_s, order_w);

  // Less travel, and the lower bound below both achieved times.
  const StepTiming& w = written.timing;
  const StepTiming& s = shortest.timing;
  EXPECT_FALSE(w.ordered);
  EXPECT_TRUE(s.ordered);
  EXPECT_NEAR(w.planned_travel_s, w.drawn_travel_s, kClockRoundingS);
  EXPECT_LT(s.planned_travel_s, w.planned_travel_s);
  EXPECT_LT(s.achieved_s, w.achieved_s);
  EXPECT_LE(s.lower_bound_s, s.achieved_s);
  EXPECT_NEAR(s.lower_bound_s, w.lower_bound_s, kClockRoundingS) << "the same poses";
  // The time model is the sim's: achieved = travel + captures, up to one
  // settle poll per pose.
  for (const StepTiming* t : {&w, &s}) {
    const double predicted = t->planned_travel_s + t->capture_s;
    EXPECT_GE(t->achieved_s, predicted - kClockRoundingS) << t->step;
    EXPECT_LE(t->achieved_s, predicted + double(t->poses) * kPollS + kClockRoundingS) << t->step;
  }
}

TEST(PoseOrder, OrderKeyIsCheckedByTheLoader) {
  EXPECT_THROW(procedure::load_procedure_string(procedure_text("fastest"), "order.yaml"),
               std::exception);
}

}  // namespace
}  // namespace ypsrig::rig::engine
