// One SCAAT tracker update (solver/tracking.hpp: predict to the flash's time,
// project the LED on the units that saw it, gate, Kalman update), ns per
// flash, on a 150 mm arc at 190 mm/s flashed at 200 Hz with 0.05 px noise.
// Target (issue 18): <= 5 µs, so a 10 kHz flash rate costs < 5 % of a core.
#include <benchmark/benchmark.h>

#include "ypsrig/solver/tracking_study.hpp"

namespace {

using namespace ypsrig::solver;

const MotionScenario& arc_scenario() {
  static const MotionScenario sc = [] {
    MotionScenarioOptions mo;
    mo.trajectory.kind = TrajectoryKind::kArc;
    mo.trajectory.start.t = Vec3(0, -150, 50);
    mo.duration_s = 4.9;  // about one turn
    return simulate_motion(paper_prototype_sensor(), ceiling_led_grid(), mo);
  }();
  return sc;
}

void run(benchmark::State& state, TrackerOptions o) {
  const Sensor s = paper_prototype_sensor();
  const auto leds = ceiling_led_grid();
  const MotionScenario& sc = arc_scenario();
  constexpr std::size_t kSettle = 100;  // initialised and settled before timing
  std::optional<ScaatTracker> tracker;
  std::size_t k = 0;
  auto restart = [&] {
    tracker.emplace(*ScaatTracker::create(s, leds, o));
    for (k = 0; k < kSettle; ++k) tracker->update(sc.flashes[k]);
  };
  restart();
  std::int64_t tracking = 0;
  for (auto _ : state) {
    if (k == sc.flashes.size()) {
      state.PauseTiming();
      restart();
      state.ResumeTiming();
    }
    const TrackUpdate u = tracker->update(sc.flashes[k++]);
    tracking += u.status == TrackStatus::kTracking;
    benchmark::DoNotOptimize(u);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["tracking_fraction"] =
      static_cast<double>(tracking) / static_cast<double>(state.iterations());
}

void BM_TrackerUpdateConstantAcceleration(benchmark::State& state) {
  run(state, TrackerOptions{});
}
BENCHMARK(BM_TrackerUpdateConstantAcceleration);

void BM_TrackerUpdateConstantVelocity(benchmark::State& state) {
  TrackerOptions o;
  o.motion = MotionModel::kConstantVelocity;
  run(state, o);
}
BENCHMARK(BM_TrackerUpdateConstantVelocity);

void BM_TrackerUpdateWithLedRefinement(benchmark::State& state) {
  TrackerOptions o;
  o.refine_leds = true;
  run(state, o);
}
BENCHMARK(BM_TrackerUpdateWithLedRefinement);

}  // namespace

BENCHMARK_MAIN();
