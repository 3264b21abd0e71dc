// Throughput of line processing (raw TCD1304 line -> peak) per method, and of
// the renderer. Bytes are raw line bytes (3694 x uint16 = 7388 B per line);
// the target for the default method is >= 1 GB/s per core.
#include <benchmark/benchmark.h>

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

}  // namespace

BENCHMARK_MAIN();
