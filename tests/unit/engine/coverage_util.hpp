// Coverage of the per-pose expanded uncertainty on a simulated rig (shared
// by tests/unit/engine/test_uncertainty_coverage.cpp and
// bench/bench_uncertainty.cpp). Measured with the sensor as built (an exact
// model: the sensor's own error is zero), so every measured pose error is
// measurement error; the share of poses whose error is within U is counted.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/rig_factory.hpp"

namespace ypsrig::rig::engine::testing {

struct Coverage {
  int poses = 0, position_inside = 0, attitude_inside = 0;
  double position() const { return double(position_inside) / poses; }
  double attitude() const { return double(attitude_inside) / poses; }
};

// `rig_file` under fixtures/rigs; `pitch`: extra registration grid axes (", pitch_deg: [...]").
// Throws std::runtime_error when the run does not complete.
inline Coverage measure_coverage(const std::string& source_dir, const std::string& rig_file,
                                 const std::string& pitch, int count, int seed) {
  const RigDescription desc = load_rig_file(source_dir + "/fixtures/rigs/" + rig_file);
  RigDevices dev = build_rig(desc);
  RigModel model;
  model.sensor = desc.world->sensor_as_built;  // an exact sensor model
  for (const auto& l : desc.leds.leds) model.leds_world_mm.push_back(l.position_world_mm);
  model.T_flange_body = desc.mount.value_or(solver::Rigid{});
  model.T_world_base = desc.base.value_or(solver::Rigid{});
  model.uncertainty = desc.uncertainty;
  HardwareExecutor exec({*dev.stage, *dev.leds, *dev.ccd, *dev.clock}, model);
  if (auto b = exec.bring_up(); !b) throw std::runtime_error(b.error().describe());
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
      std::to_string(count) + ", seed: " + std::to_string(seed) +
      ", inside: field_of_view, x: [-200, 200], y: [-200, 200], z: [0, 180], "
      "yaw_deg: [-170, 170]" +
      (pitch.empty() ? "" : ", pitch_deg: [-12, 12]") +
      "}}\n"
      "      limits:\n"
      "        position_error_mm: {max: 3.0}\n";
  const auto proc = procedure::load_procedure_string(text, "coverage.yaml");
  const std::filesystem::path db =
      std::filesystem::temp_directory_path() /
      ("ypsrig-coverage-" + std::to_string(::getpid()) + "-" + rig_file + ".db");
  std::filesystem::remove(db);
  Coverage c;
  {
    auto j = journal::Journal::open(db.string(), journal::Durability::kProcessCrash);
    if (!j) throw std::runtime_error(j.error().describe());
    const auto run = *j->begin_run({});
    RunControl control;
    Sequencer seq(proc, exec, *dev.clock, control, &*j, run);
    const auto rep = seq.run();
    if (rep.outcome == Outcome::kError || rep.outcome == Outcome::kAborted)
      throw std::runtime_error("coverage run: " + rep.message);
    const auto poses = j->poses(run, "accuracy", 1);
    if (!poses) throw std::runtime_error(poses.error().describe());
    for (const auto& p : *poses) {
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
  for (const char* ext : {"", "-wal", "-shm"}) std::filesystem::remove(db.string() + ext);
  return c;
}

}  // namespace ypsrig::rig::engine::testing
