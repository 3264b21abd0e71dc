// Coverage of the per-pose expanded uncertainty where the truth is known:
// on the simulated rigs (fixtures/rigs/sim.yaml and sim-tilt.yaml, their
// declared `uncertainty` terms), measured with the sensor as built (an exact
// model: the sensor's own error is zero), every measured pose error is
// measurement error — image noise, the simulated stage's kinematic errors the
// sequencer does not model, the registration of X and Y. The share of poses
// whose error lies within U must be ~95 %.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/rig_factory.hpp"

namespace ypsrig::rig::engine {
namespace {

namespace fs = std::filesystem;
const std::string kSource = YPSRIG_SOURCE_DIR;

// >= 400 poses (the bound); the share's sampling sd is then
// sqrt(0.95 * 0.05 / 400) = 1.1 %, and the band below is the issue's.
constexpr int kPoses = 400;
constexpr double kMinCoverage = 0.93;
constexpr double kMaxCoverage = 0.97;

struct Coverage {
  int poses = 0, position_inside = 0, attitude_inside = 0;
  double position() const { return double(position_inside) / poses; }
  double attitude() const { return double(attitude_inside) / poses; }
};

Coverage measure_coverage(const std::string& rig_file, const std::string& pitch) {
  const RigDescription desc = load_rig_file(kSource + "/fixtures/rigs/" + rig_file);
  RigDevices dev = build_rig(desc);
  RigModel model;
  model.sensor = desc.world->sensor_as_built;  // an exact sensor model
  for (const auto& l : desc.leds.leds) model.leds_world_mm.push_back(l.position_world_mm);
  model.T_flange_body = desc.mount.value_or(solver::Rigid{});
  model.T_world_base = desc.base.value_or(solver::Rigid{});
  model.uncertainty = desc.uncertainty;
  HardwareExecutor exec({*dev.stage, *dev.leds, *dev.ccd, *dev.clock}, model);
  EXPECT_TRUE(exec.bring_up());
  const std::string text =
      "procedure: coverage\nversion: 1\n"
      "setup:\n  - {name: home, home: all}\n"
      "main:\n"
      "  - register:\n"
      "      name: registration\n"
      "      poses: {grid: {x: [-150, 150], y: [-150, 150], z: [40], yaw_deg: [-120, 0, 120]" +
      pitch +
      "}}\n"
      "      min_rotation_deg: 90\n"
      "  - measure:\n"
      "      name: accuracy\n"
      "      poses: {random: {count: " +
      std::to_string(kPoses) +
      ", seed: 2919, inside: field_of_view, x: [-200, 200], y: [-200, 200], z: [0, 180], "
      "yaw_deg: [-170, 170]" +
      (pitch.empty() ? "" : ", pitch_deg: [-12, 12]") +
      "}}\n"
      "      limits:\n"
      "        position_error_mm: {max: 3.0}\n";
  const auto proc = procedure::load_procedure_string(text, "coverage.yaml");
  const fs::path db = fs::temp_directory_path() /
                      ("ypsrig-coverage-" + std::to_string(::getpid()) + "-" + rig_file + ".db");
  fs::remove(db);
  Coverage c;
  {
    auto j = journal::Journal::open(db.string(), journal::Durability::kProcessCrash);
    EXPECT_TRUE(j);
    const auto run = *j->begin_run({});
    RunControl control;
    Sequencer seq(proc, exec, *dev.clock, control, &*j, run);
    const auto rep = seq.run();
    EXPECT_NE(rep.outcome, Outcome::kError) << rep.message;
    for (const auto& p : *j->poses(run, "accuracy", 1)) {
      if (p.status != "ok") continue;
      const solver::Vec3 t_ref(p.truth[0], p.truth[1], p.truth[2]);
      const solver::Vec3 t_sol(p.solved[0], p.solved[1], p.solved[2]);
      const solver::Quat q_ref(p.truth[3], p.truth[4], p.truth[5], p.truth[6]);
      const solver::Quat q_sol(p.solved[3], p.solved[4], p.solved[5], p.solved[6]);
      ++c.poses;
      c.position_inside += (t_sol - t_ref).norm() <= p.position_uncertainty_mm ? 1 : 0;
      c.attitude_inside += q_ref.angularDistance(q_sol) <= p.attitude_uncertainty_rad ? 1 : 0;
    }
  }
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(db.string() + ext);
  return c;
}

TEST(UncertaintyCoverage, SimRigPositionAndAttitudeWithin93To97Percent) {
  const Coverage c = measure_coverage("sim.yaml", "");
  ASSERT_GE(c.poses, kPoses * 9 / 10) << "most poses solved";
  RecordProperty("position_coverage", std::to_string(c.position()));
  RecordProperty("attitude_coverage", std::to_string(c.attitude()));
  EXPECT_GE(c.position(), kMinCoverage);
  EXPECT_LE(c.position(), kMaxCoverage);
  EXPECT_GE(c.attitude(), kMinCoverage);
  EXPECT_LE(c.attitude(), kMaxCoverage);
}

TEST(UncertaintyCoverage, TiltedSimRigPositionAndAttitudeWithin93To97Percent) {
  const Coverage c = measure_coverage("sim-tilt.yaml", ", pitch_deg: [-10, 10]");
  ASSERT_GE(c.poses, kPoses * 9 / 10) << "most poses solved";
  RecordProperty("position_coverage", std::to_string(c.position()));
  RecordProperty("attitude_coverage", std::to_string(c.attitude()));
  EXPECT_GE(c.position(), kMinCoverage);
  EXPECT_LE(c.position(), kMaxCoverage);
  EXPECT_GE(c.attitude(), kMinCoverage);
  EXPECT_LE(c.attitude(), kMaxCoverage);
}

}  // namespace
}  // namespace ypsrig::rig::engine
