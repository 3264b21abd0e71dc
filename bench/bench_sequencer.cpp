// Sequencer costs that do not depend on hardware: committing one pose to the
// journal (9 LEDs x 3 units, as on sim.yaml) under both durability settings,
// and expanding pose plans; and whole measure runs on the simulated rig
// (fixtures/rigs/sim.yaml, simulated clock: no waiting, so the time is the
// controller's plus the simulation's line rendering), with poses per second
// and the peak RSS growth between run lengths. Run: build/bench/bench_sequencer
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>

#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/engine/sequencer.hpp"
#include "ypsrig/rig/rig_factory.hpp"

#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/procedure/pose_plan.hpp"

namespace {

namespace fs = std::filesystem;
using namespace ypsrig::rig;

journal::PoseRecord pose(std::int64_t i) {
  journal::PoseRecord p;
  p.step = "static";
  p.index = i;
  p.commanded = {double(i), 0, 60, 0, 0, 0};
  p.actual = p.commanded;
  p.truth = {0, 0, 145, 1, 0, 0, 0};
  p.solved = p.truth;
  p.status = "ok";
  for (int led = 0; led < 9; ++led)
    for (int u = 0; u < 3; ++u) p.observations.push_back({led, u, 1824.0 + u, "ok"});
  return p;
}

void commit(benchmark::State& state, journal::Durability d) {
  const auto db =
      fs::temp_directory_path() / ("ypsrig-bench-" + std::to_string(::getpid()) + ".db");
  fs::remove(db);
  auto j = journal::Journal::open(db.string(), d);
  if (!j) {
    state.SkipWithError(j.error().describe().c_str());
    return;
  }
  const auto run = *j->begin_run({});
  std::int64_t i = 0;
  for (auto _ : state)
    if (!j->commit_pose(run, pose(i++))) state.SkipWithError("commit failed");
  state.SetItemsProcessed(state.iterations());
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(db.string() + ext);
}

void BM_JournalCommitPose_PowerLoss(benchmark::State& s) {
  commit(s, journal::Durability::kPowerLoss);
}
void BM_JournalCommitPose_ProcessCrash(benchmark::State& s) {
  commit(s, journal::Durability::kProcessCrash);
}
BENCHMARK(BM_JournalCommitPose_PowerLoss)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_JournalCommitPose_ProcessCrash)->Unit(benchmark::kMicrosecond);

void BM_ExpandRandomPlan10000(benchmark::State& state) {
  const auto p = procedure::load_procedure_string(
      "procedure: b\nversion: 1\nmain:\n  - measure: {poses: {random: {count: 10000, seed: 1, "
      "x: [-100, 100], y: [-100, 100], z: [0, 100], yaw_deg: [-180, 180]}}}\n",
      "bench.yaml");
  const auto& plan = std::get<procedure::MeasureStep>(p.main[0].body).poses;
  for (auto _ : state)
    benchmark::DoNotOptimize(procedure::expand(plan, procedure::StageEnvelope::unlimited(), 3));
}
BENCHMARK(BM_ExpandRandomPlan10000)->Unit(benchmark::kMillisecond);

long max_rss_kb() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

// One measure step of state.range(0) random poses on the simulated rig.
void BM_SimMeasureRun(benchmark::State& state) {
  const auto src = fs::path(__FILE__).parent_path().parent_path();
  const auto desc = load_rig_file((src / "fixtures/rigs/sim.yaml").string());
  const auto n = state.range(0);
  const auto proc = procedure::load_procedure_string(
      "procedure: b\nversion: 1\nsetup:\n  - home: all\nmain:\n  - measure: {name: m, poses: "
      "{random: {count: " +
          std::to_string(n) +
          ", seed: 1, inside: field_of_view, x: [-200, 200], y: [-200, 200], z: [0, 180], "
          "yaw_deg: [-170, 170]}}, limits: {point_error_mm: {stat: p95, max: 1000}}}\n",
      "bench.yaml");
  const auto db =
      fs::temp_directory_path() / ("ypsrig-bench-run-" + std::to_string(::getpid()) + ".db");
  const long rss0 = max_rss_kb();
  double seconds = 0;
  for (auto _ : state) {
    state.PauseTiming();
    fs::remove(db);
    auto devices = build_rig(desc);
    engine::RigModel model;
    model.sensor = desc.world->sensor_as_built;
    for (const auto& l : desc.leds.leds) model.leds_world_mm.push_back(l.position_world_mm);
    model.T_flange_body = desc.world->T_flange_body;
    model.T_world_base = desc.world->T_world_base;
    engine::HardwareExecutor exec({*devices.stage, *devices.leds, *devices.ccd, *devices.clock},
                                  model);
    auto j = journal::Journal::open(db.string(), journal::Durability::kProcessCrash);
    if (!j || !exec.bring_up()) {
      state.SkipWithError("cannot set up the sim rig");
      return;
    }
    const auto run = *j->begin_run({});
    engine::RunControl control;
    engine::Sequencer seq(proc, exec, *devices.clock, control, &*j, run);
    state.ResumeTiming();
    const auto t0 = std::chrono::steady_clock::now();
    const auto rep = seq.run();
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (rep.outcome != journal::Outcome::kPass) state.SkipWithError(rep.message.c_str());
  }
  state.counters["poses_per_s"] = double(n) * double(state.iterations()) / seconds;
  state.counters["ms_per_pose"] = 1e3 * seconds / (double(n) * double(state.iterations()));
  state.counters["peak_rss_growth_kB"] = double(max_rss_kb() - rss0);
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(db.string() + ext);
}
BENCHMARK(BM_SimMeasureRun)->Arg(50)->Arg(400)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
