// Solver hot paths, ns per call: reconstruction of one LED, pose from three
// LEDs (direct ML and Horn), the field-of-view check a sequencer makes
// before each pose; and one LED re-survey fit (ms). Targets on the lead's
// machine: direct pose <= 20 µs, reconstruction <= 200 ns.
#include <benchmark/benchmark.h>

#include <random>

#include "ypsrig/solver/calibration.hpp"
#include "ypsrig/solver/fov.hpp"
#include "ypsrig/solver/led_survey.hpp"
#include "ypsrig/solver/pose.hpp"
#include "ypsrig/solver/reconstruction.hpp"
#include "ypsrig/solver/tracking_study.hpp"

namespace {

using namespace ypsrig::solver;

std::vector<Vec3> ceiling_leds() {
  return {Vec3(250, 0, 2000), Vec3(-125, 216.5, 2010), Vec3(-125, -216.5, 1990)};
}

const Rigid& test_pose() {
  static const Rigid T =
      rigid_from_xyz_rpy(Vec3(40, -30, 50), {deg2rad(37), deg2rad(4), deg2rad(-6)});
  return T;
}

// Noisy observations (0.05 px, seeded) so the solvers iterate as in use.
std::vector<LedObservation> observations(const Sensor& s) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.0004);
  std::vector<LedObservation> obs;
  for (const Vec3& a : ceiling_leds()) {
    LedObservation o{a, {}};
    for (std::size_t i = 0; i < s.size(); ++i)
      o.y_mm.push_back(*s.reading_mm(i, test_pose().inverse().apply(a)) + noise(rng));
    obs.push_back(std::move(o));
  }
  return obs;
}

void BM_Reconstruct(benchmark::State& state) {
  const Sensor s = paper_prototype_sensor();
  const Vec3 p(300, 200, 2000);
  std::vector<std::optional<double>> rd;
  for (std::size_t i = 0; i < s.size(); ++i) rd.push_back(s.reading_mm(i, p));
  for (auto _ : state) benchmark::DoNotOptimize(reconstruct(s, rd));
}
BENCHMARK(BM_Reconstruct);

void BM_PoseDirect3Leds(benchmark::State& state) {
  const Sensor s = paper_prototype_sensor();
  const auto obs = observations(s);
  for (auto _ : state) benchmark::DoNotOptimize(solve_pose_direct(s, obs));
}
BENCHMARK(BM_PoseDirect3Leds);

void BM_PoseHorn3Leds(benchmark::State& state) {
  const Sensor s = paper_prototype_sensor();
  const auto obs = observations(s);
  for (auto _ : state) benchmark::DoNotOptimize(solve_pose_horn(s, obs));
}
BENCHMARK(BM_PoseHorn3Leds);

void BM_PosePaper3Leds(benchmark::State& state) {
  const Sensor s = paper_prototype_sensor();
  const auto obs = observations(s);
  for (auto _ : state) benchmark::DoNotOptimize(solve_pose_paper(s, obs));
}
BENCHMARK(BM_PosePaper3Leds);

void BM_PoseCrb3Leds(benchmark::State& state) {
  const Sensor s = paper_prototype_sensor();
  const auto leds = ceiling_leds();
  for (auto _ : state) benchmark::DoNotOptimize(pose_crb(s, test_pose(), leds, 0.0004));
}
BENCHMARK(BM_PoseCrb3Leds);

// A 10 x 10 LED ceiling grid, 400 mm pitch: what the sequencer checks per pose.
std::vector<Vec3> led_grid() {
  std::vector<Vec3> g;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) g.emplace_back(-1800 + 400 * i, -1800 + 400 * j, 2000);
  return g;
}

void BM_VisibleLeds100(benchmark::State& state) {
  const Sensor s = paper_prototype_sensor();
  const auto leds = led_grid();
  for (auto _ : state) benchmark::DoNotOptimize(visible_leds(s, test_pose(), leds));
}
BENCHMARK(BM_VisibleLeds100);

void BM_FieldOfViewVisibleLeds100(benchmark::State& state) {
  const Sensor s = paper_prototype_sensor();
  const FieldOfView fov(s);
  const auto leds = led_grid();
  for (auto _ : state) benchmark::DoNotOptimize(fov.visible_leds(test_pose(), leds));
}
BENCHMARK(BM_FieldOfViewVisibleLeds100);

void BM_MeasurableRegion(benchmark::State& state) {
  const FieldOfView fov(paper_prototype_sensor());
  for (auto _ : state) benchmark::DoNotOptimize(measurable_region_level(fov, 2000));
}
BENCHMARK(BM_MeasurableRegion);

// The LED re-survey of rig qualification: the 5 x 5 grid from 60 poses of an
// X-Y-Z-yaw stage (~2800 readings, 0.05 px), a 1 mm survey as the prior.
void BM_LedSurvey60Poses(benchmark::State& state) {
  const Sensor s = paper_prototype_sensor();
  const auto leds = ceiling_led_grid();
  const Rigid X = rigid_from_xyz_rpy(Vec3(0.35, -0.22, 85.4), {deg2rad(0.4), 0, 0});
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> xy(-300, 300), z(0, 200), yaw(-kPi, kPi);
  std::normal_distribution<double> n01;
  std::vector<LedSurveyPose> poses;
  for (int i = 0; i < 60; ++i) {
    LedSurveyPose p{rigid_from_xyz_rpy(Vec3(xy(rng), xy(rng), z(rng)), {yaw(rng), 0, 0}), {}};
    const Rigid T_body_world = (p.T_base_flange * X).inverse();
    std::vector<Vec3> body;
    for (const Vec3& a : leds) body.push_back(T_body_world.apply(a));
    for (auto& pt : synthetic_points(s, body, 0.05, 100 + std::uint64_t(i)))
      p.y_mm.push_back(std::move(pt.y_mm));
    poses.push_back(std::move(p));
  }
  LedSurveyPrior prior;
  for (const Vec3& a : leds) {
    prior.leds_world_mm.push_back(a + Vec3(n01(rng), n01(rng), n01(rng)));
    prior.leds_sigma_mm.push_back(Vec3::Ones());
  }
  prior.T_world_base = {Rigid::identity(), 0.01, 5.0};
  prior.T_flange_body = {rigid_from_xyz_rpy(Vec3(0, 0, 85), {0, 0, 0}), 0.01, 5.0};
  for (auto _ : state) benchmark::DoNotOptimize(resurvey_leds(s, poses, prior));
}
BENCHMARK(BM_LedSurvey60Poses)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
