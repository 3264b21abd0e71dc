// Throughput of line processing (raw TCD1304 line -> peak) per method, and of
// the renderer. Bytes are raw line bytes (3694 x uint16 = 7388 B per line);
// the target for the default method is >= 1 GB/s per core. The
// renderer's noise generators are compared here too (why line_render.cpp
// draws its Gaussians with Boost.Random's ziggurat).
// Run: build/bench/bench_lines [--benchmark_filter=Gaussian|Render]
#include <benchmark/benchmark.h>

#include <boost/random/lagged_fibonacci.hpp>
#include <boost/random/normal_distribution.hpp>
#include <boost/random/taus88.hpp>
#include <ext/random>
#include <random>
#include <vector>

#include "ypsrig/solver/line_peaks.hpp"
#include "ypsrig/solver/sensor.hpp"

namespace {

using namespace ypsrig::solver;

constexpr int kLines = 64;  // distinct lines cycled through (positions across the CCD)

std::vector<std::vector<std::uint16_t>> rendered_lines() {
  const Sensor sensor = paper_prototype_sensor();
  RenderConditions c;
  c.ambient_e_per_px_per_s = 2e4;
  Tcd1304Electronics e;
  std::mt19937_64 rng(4242);
  std::uniform_real_distribution<double> xy(-400, 400);
  std::vector<std::vector<std::uint16_t>> lines;
  while (static_cast<int>(lines.size()) < kLines) {
    const LineEmitter led{Vec3(xy(rng), xy(rng), 2000), 5e7, 5.0};
    if (!sensor.visible_on_all(led.p_body_mm)) continue;
    const LineEmitter one[] = {led};
    lines.push_back(render_raw_line(sensor.units[lines.size() % 3], sensor.ccd, one, c, e, rng));
  }
  return lines;
}

void BM_ProcessLine(benchmark::State& state, PeakMethod method) {
  const auto lines = rendered_lines();
  const CcdGeometry ccd = CcdGeometry::tcd1304();
  LineScratch scratch(ccd);
  PeakOptions opt;
  opt.method = method;
  std::size_t i = 0;
  int not_ok = 0;
  for (auto _ : state) {
    const auto r = process_line(lines[i], ccd, {}, opt, scratch);
    benchmark::DoNotOptimize(r);
    if (r->status != PeakStatus::kOk) ++not_ok;
    i = (i + 1) % lines.size();
  }
  state.SetBytesProcessed(state.iterations() * ccd.raw_elements *
                          static_cast<std::int64_t>(sizeof(std::uint16_t)));
  state.SetItemsProcessed(state.iterations());
  state.counters["not_ok"] = not_ok;
}
BENCHMARK_CAPTURE(BM_ProcessLine, matched_filter_default, PeakMethod::kMatchedFilter);
BENCHMARK_CAPTURE(BM_ProcessLine, gaussian_fit, PeakMethod::kGaussianFit);
BENCHMARK_CAPTURE(BM_ProcessLine, centroid, PeakMethod::kCentroid);

// With a dark line subtracted.
void BM_ProcessLineWithDark(benchmark::State& state) {
  const auto lines = rendered_lines();
  const CcdGeometry ccd = CcdGeometry::tcd1304();
  const auto dark = prepare_dark_line(lines[0], ccd).value();
  LineScratch scratch(ccd);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto r = process_line(lines[i], ccd, dark, PeakOptions{}, scratch);
    benchmark::DoNotOptimize(r);
    i = (i + 1) % lines.size();
  }
  state.SetBytesProcessed(state.iterations() * ccd.raw_elements *
                          static_cast<std::int64_t>(sizeof(std::uint16_t)));
}
BENCHMARK(BM_ProcessLineWithDark);

// The renderer (simulator cost per unit line).
void BM_RenderLine(benchmark::State& state) {
  const Sensor sensor = paper_prototype_sensor();
  const LineEmitter led[] = {LineEmitter{Vec3(30, -20, 2000), 5e7, 5.0}};
  std::mt19937_64 rng(1);
  for (auto _ : state) {
    auto raw = render_raw_line(sensor.units[0], sensor.ccd, led, RenderConditions{},
                               Tcd1304Electronics{}, rng);
    benchmark::DoNotOptimize(raw);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RenderLine);

// One unit's line as the simulated rig (fixtures/rigs/sim.yaml) draws it: the
// chip's fixed pattern precomputed, ambient and dark signal ~100 e-.
void BM_RenderLineSimRig(benchmark::State& state) {
  const Sensor sensor = paper_prototype_sensor();
  const LineEmitter led[] = {LineEmitter{Vec3(30, -20, 2000), 5e7, 5.0}};
  RenderConditions c;
  c.ambient_e_per_px_per_s = 2000;
  Tcd1304Electronics e;
  e.prnu_rms = 0.005;
  e.dsnu_rms = 0.02;
  const FixedPattern fp = fixed_pattern(sensor.ccd, e);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(sensor.ccd.raw_elements));
  std::mt19937_64 rng(1);
  for (auto _ : state) {
    const auto expected = expected_electrons(sensor.units[0], sensor.ccd, led, c, e, fp);
    render_raw_line_from_expected(expected, sensor.ccd, c, e, rng, raw);
    benchmark::DoNotOptimize(raw.data());
  }
  state.SetItemsProcessed(state.iterations() * sensor.ccd.raw_elements);  // pixels
}
BENCHMARK(BM_RenderLineSimRig);

// The noise draws, one per pixel (items = draws).
template <class Engine, class Dist>
void gaussian(benchmark::State& state) {
  Engine eng(12345u);
  Dist z(0.0, 1.0);
  double sum = 0;
  for (auto _ : state) sum += z(eng);
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations());
}
void BM_GaussianStdPolarMt64(benchmark::State& s) {
  gaussian<std::mt19937_64, std::normal_distribution<double>>(s);
}
void BM_GaussianBoostZigguratMt64(benchmark::State& s) {
  gaussian<std::mt19937_64, boost::random::normal_distribution<double>>(s);
}
void BM_GaussianBoostZigguratSfmt64(benchmark::State& s) {
  gaussian<__gnu_cxx::sfmt19937_64, boost::random::normal_distribution<double>>(s);
}
void BM_GaussianBoostZigguratTaus88(benchmark::State& s) {
  gaussian<boost::random::taus88, boost::random::normal_distribution<double>>(s);
}
void BM_GaussianBoostZigguratLaggedFib607(benchmark::State& s) {
  gaussian<boost::random::lagged_fibonacci607, boost::random::normal_distribution<double>>(s);
}
BENCHMARK(BM_GaussianStdPolarMt64);
BENCHMARK(BM_GaussianBoostZigguratMt64);
BENCHMARK(BM_GaussianBoostZigguratSfmt64);
BENCHMARK(BM_GaussianBoostZigguratTaus88);
BENCHMARK(BM_GaussianBoostZigguratLaggedFib607);

// What the renderer did per pixel before: a Poisson distribution constructed
// for each pixel's mean (~100 e-), plus a read-noise Gaussian.
void BM_PoissonPerPixelStd(benchmark::State& state) {
  std::mt19937_64 eng(12345u);
  std::normal_distribution<double> z(0.0, 1.0);
  double sum = 0, mean = 100;
  for (auto _ : state) {
    sum += static_cast<double>(std::poisson_distribution<long>(mean)(eng)) + 60 * z(eng);
    mean = mean < 120 ? mean + 0.01 : 100;  // a new mean per pixel, as on a line
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PoissonPerPixelStd);

}  // namespace

BENCHMARK_MAIN();
