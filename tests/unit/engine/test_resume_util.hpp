// Helpers of the resume tests: the canonical record of a run with its
// volatile fields blanked, and an in-process run of a procedure on a fresh
// simulated rig (a fresh world and clock, as in a new process).
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <string>

#include "unit/reports/report_test_util.hpp"
#include "ypsrig/foundation/digest.hpp"
#include "ypsrig/reports/writers.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/engine/resume.hpp"
#include "ypsrig/rig/engine/sequencer.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/report_loader.hpp"
#include "ypsrig/rig/rig_factory.hpp"

namespace ypsrig::rig::testing {

inline const std::string kSource = YPSRIG_SOURCE_DIR;
inline const std::string kSimRig = kSource + "/fixtures/rigs/sim.yaml";
inline const std::string kCrashProcedure = kSource + "/tests/unit/engine/crash-trial.yaml";
// The as-built sensor's calibration (what an acceptance run measures with).
inline const std::string kCrashCalibration =
    kSource + "/tests/unit/engine/crash-trial-calibration.yaml";

// load_record -> to_json with what differs between two runs of the same
// procedure that is not a result blanked: wall and run-clock times, the run
// id, the command line (which names --resume RUN), the host (none recorded
// today; strip_volatile covers a hostname attribute).
inline std::string canonical_record(journal::Journal& j, journal::RunId run) {
  auto rec = load_record(j, run);
  if (!rec) return "cannot load run " + std::to_string(run) + ": " + rec.error().describe();
  rec->start_time_millis = rec->end_time_millis = 0;
  for (const char* key : {"run_id", "command_line", "started_utc", "finished_utc", "host"})
    rec->metadata.erase(key);
  return reports::testing::strip_volatile(reports::to_json(*rec));
}

// A whole `ypsrig run --calibration kCrashCalibration` in-process: fresh rig from the rig file, the
// journal identity as a RunSession records it (hashes included, so plan_resume accepts it), the
// rig's state snapshots on. `resume` = plan_resume's `which`.
struct InProcessRun {
  journal::RunId run = 0;
  engine::RunReport report;
  std::int64_t replayed = 0, restored = 0;
};

inline journal::RunIdentity identity(const std::string& procedure, const std::string& rig) {
  journal::RunIdentity id;
  id.procedure_name = "test";
  id.procedure_version = "1";
  id.station = "unit-test";
  id.software_version = "test";
  id.procedure_path = procedure;
  id.procedure_sha256 = *ypsrig::sha256_file(procedure);
  id.rig_path = rig;
  id.rig_sha256 = *ypsrig::sha256_file(rig);
  return id;
}

// What `--calibration kCrashCalibration` measures with on the rig `desc`
// (as a RunSession: poses in shortest-travel order).
inline engine::RigModel calibrated_model(const RigDescription& desc) {
  return engine::RigModel::from(desc, load_calibration_file(kCrashCalibration));
}

// `on_pose` / `on_step` may request a stop through the RunControl given.
struct Cut {
  std::function<void(engine::RunControl&, const std::string& step, std::int64_t k)> on_pose;
  std::function<void(engine::RunControl&, const engine::StepReport&)> on_step;
  bool close_run = true;  // false: leave the run RUNNING, as a killed process does
};

inline InProcessRun run_in_process(journal::Journal& j, const std::string& procedure,
                                   const std::string& resume = "", const Cut& cut = {}) {
  InProcessRun out;
  auto parsed = procedure::parse_procedure_file(procedure);
  EXPECT_TRUE(parsed.errors.empty());
  const RigDescription desc = load_rig_file(kSimRig);
  RigDevices dev = build_rig(desc);
  const engine::RigModel model = calibrated_model(desc);
  engine::HardwareExecutor exec({*dev.stage, *dev.leds, *dev.ccd, *dev.clock}, model);
  exec.set_rig_state(dev.state.get());
  const auto id = identity(procedure, kSimRig);
  if (!resume.empty()) {
    auto plan = engine::plan_resume(j, resume, id);
    EXPECT_TRUE(plan) << plan.error().describe();
    if (!plan) return out;
    exec.set_replay(std::move(plan->replay));
    out.run = *j.begin_resumed_run(id, plan->from);
  } else {
    out.run = *j.begin_run(id);
  }
  EXPECT_TRUE(exec.bring_up());
  engine::RunControl control;
  engine::SequencerOptions opt;
  std::int64_t poses = 0;
  if (cut.on_pose)
    opt.on_pose = [&](const std::string& step, std::int64_t, std::int64_t) {
      cut.on_pose(control, step, ++poses);
    };
  if (cut.on_step) opt.on_step = [&](const engine::StepReport& s) { cut.on_step(control, s); };
  engine::Sequencer seq(parsed.procedure, exec, *dev.clock, control, &j, out.run);
  out.report = seq.run(opt);
  if (cut.close_run) {
    EXPECT_TRUE(j.finish_run(out.run, out.report.outcome, out.report.message));
  }
  out.replayed = exec.replayed_poses();
  out.restored = exec.restored_states();
  return out;
}

}  // namespace ypsrig::rig::testing
