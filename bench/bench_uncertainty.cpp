// Coverage of the expanded uncertainty where the truth is known, at a size
// the unit test cannot afford: 2000 random poses on each simulated rig
// (tests/unit/engine/coverage_util.hpp), and the GUM Supplement 1 check of
// the coverage radius with 10^6 draws. Counters: the share of poses (draws)
// whose error lies within U; it should be 0.95.
//
//   build/default/bench/bench_uncertainty
#include <benchmark/benchmark.h>

#include <Eigen/Dense>
#include <random>

#include "../tests/unit/engine/coverage_util.hpp"
#include "ypsrig/solver/uncertainty.hpp"

namespace {

using ypsrig::rig::engine::testing::measure_coverage;
const std::string kSource = YPSRIG_SOURCE_DIR;
constexpr int kPoses = 2000;

void Coverage(benchmark::State& state, const char* rig, const char* pitch) {
  ypsrig::rig::engine::testing::Coverage c;
  for (auto _ : state) c = measure_coverage(kSource, rig, pitch, kPoses, 106);
  state.counters["poses"] = c.poses;
  state.counters["position_coverage"] = c.position();
  state.counters["attitude_coverage"] = c.attitude();
}
BENCHMARK_CAPTURE(Coverage, SimRig, "sim.yaml", "")->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK_CAPTURE(Coverage, TiltedSimRig, "sim-tilt.yaml", ", pitch_deg: [-10, 10]")
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

// GUM-S1: P(|e| <= coverage_radius(S)) for e ~ N(0, S), S random.
void CoverageRadiusMonteCarlo(benchmark::State& state) {
  std::mt19937_64 rng(14253);
  std::normal_distribution<double> n(0, 1);
  long inside = 0, total = 0;
  for (auto _ : state) {
    for (int s = 0; s < 100; ++s) {
      Eigen::Matrix3d A;
      for (int i = 0; i < 9; ++i) A(i / 3, i % 3) = n(rng) * (1 + s % 7);
      const Eigen::Matrix3d S = A * A.transpose() + Eigen::Matrix3d::Identity() * 1e-9;
      const double r = ypsrig::solver::coverage_radius(S);
      const Eigen::Matrix3d L = S.llt().matrixL();
      for (int k = 0; k < 10000; ++k, ++total)
        inside += (L * Eigen::Vector3d(n(rng), n(rng), n(rng))).norm() <= r ? 1 : 0;
    }
  }
  state.counters["coverage"] = double(inside) / double(total);
}
BENCHMARK(CoverageRadiusMonteCarlo)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
