// Sequencer costs that do not depend on hardware: committing one pose to the
// journal (9 LEDs x 3 units, as on sim.yaml) under both durability settings,
// and expanding pose plans. Run: build/bench/bench_sequencer
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>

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

}  // namespace

BENCHMARK_MAIN();
