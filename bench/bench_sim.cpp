// Cost of the simulated rig (fixtures/rigs/sim.yaml): one line set (3 units
// rendered with noise), one stage poll, and a whole flash of one LED
// (set_only + capture) — what a simulated run spends per measurement.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>

#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/drivers/clock.hpp"
#include "ypsrig/drivers/sim/sim_world.hpp"
#include "ypsrig/rig/rig_factory.hpp"

namespace {

using namespace std::chrono_literals;
using ypsrig::drivers::Device;

// The source tree from this file's own path (CMake compiles it by absolute path).
std::string sim_rig() {
  return (std::filesystem::path(__FILE__).parent_path().parent_path() / "fixtures/rigs/sim.yaml")
      .string();
}

struct SimBench {
  ypsrig::rig::RigDescription rig = ypsrig::rig::load_rig_file(sim_rig());
  ypsrig::rig::RigDevices dev = ypsrig::rig::build_rig(rig);
  SimBench() {
    for (Device* d :
         std::initializer_list<Device*>{dev.stage.get(), dev.leds.get(), dev.ccd.get()}) {
      (void)d->configure();
      (void)d->activate();
    }
    (void)dev.stage->home();
    (void)ypsrig::drivers::wait_until_settled(*dev.stage, *dev.clock, 60s);
  }
};

void BM_RenderLineSet(benchmark::State& state) {
  SimBench b;
  (void)b.dev.leds->set_only(12);
  for (auto _ : state) benchmark::DoNotOptimize(b.dev.world->render_lines(5000us));
}
BENCHMARK(BM_RenderLineSet)->Unit(benchmark::kMillisecond);

// The same line set on a world of its own with range(0) render threads (1:
// the caller alone): wall time against the caller's CPU shows what the pool
// gains.
void BM_RenderLineSetThreads(benchmark::State& state) {
  auto cfg = ypsrig::rig::sim_world_config(ypsrig::rig::load_rig_file(sim_rig()));
  cfg.render_threads = static_cast<std::size_t>(state.range(0));
  ypsrig::drivers::SimClock clock(0.0);
  ypsrig::drivers::sim::SimWorld world(cfg, clock);
  world.set_led(12, true);
  for (auto _ : state) benchmark::DoNotOptimize(world.render_lines(5000us));
}
BENCHMARK(BM_RenderLineSetThreads)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMicrosecond);

void BM_FlashOneLed(benchmark::State& state) {
  SimBench b;
  std::size_t k = 0;
  for (auto _ : state) {
    (void)b.dev.leds->set_only(k++ % b.dev.leds->size());
    benchmark::DoNotOptimize(b.dev.ccd->capture(1s));
  }
}
BENCHMARK(BM_FlashOneLed)->Unit(benchmark::kMillisecond);

void BM_StagePoll(benchmark::State& state) {
  SimBench b;
  for (auto _ : state) benchmark::DoNotOptimize(b.dev.stage->poll());
}
BENCHMARK(BM_StagePoll);

}  // namespace

BENCHMARK_MAIN();
