// Throughput of line processing (raw TCD1304 line -> peak) per method, and of
// the renderer. Bytes are raw line bytes (3694 x uint16 = 7388 B per line);
// the target for the default method is >= 1 GB/s per core. The
// renderer's noise generators are compared here too (why line_render.cpp
// draws its Gaussians with Boost.Random's ziggurat).
// Run: build/bench/bench_lines [--benchmark_filter=Gaussian|Render]
#include <benchmark/benchmark.h>

#include <algorithm>
#include <boost/random/lagged_fibonacci.hpp>
#include <boost/random/normal_distribution.hpp>
#include <boost/random/taus88.hpp>
#include <cmath>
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

// ---- smeared lines (issue 18) ----

// The defocused LED of tests/unit/lines (16 px image, 3.5 px blur) at peak
// SNR snr, smeared by smear_px, on a 512-px CCD (the finder's cost does not
// depend on the CCD's length beyond the block scan).
struct SmearBench {
  CcdGeometry ccd;
  RenderConditions cond;
  Tcd1304Electronics e;
  LineImage img{256, 1, 16.245, 3.496, 1.0};
  std::vector<std::vector<double>> expected;  // at 10 sub-pixel phases
  static constexpr int kPhases = 10;
  SmearBench(double smear_px, double snr) {
    ccd.effective_pixels = 512;
    ccd.raw_elements = ccd.leading_elements + 512 + 14;
    cond.ambient_e_per_px_per_s = 2e4;
    const double bg = (e.dark_current_e_per_s + cond.ambient_e_per_px_per_s) * cond.integration_s;
    img.smear_px = smear_px;
    std::vector<double> unit(512, 0.0);
    add_line_profile_e(img, unit);
    img.electrons =
        snr * std::sqrt(pixel_variance_e2(bg, e)) / *std::max_element(unit.begin(), unit.end());
    for (int k = 0; k < kPhases; ++k) {
      LineImage at = img;
      at.u_px = 256 + static_cast<double>(k) / kPhases;
      expected.emplace_back(512, bg);
      add_line_profile_e(at, expected.back());
    }
  }
  double u_true(int i) const { return 256 + static_cast<double>(i % kPhases) / kPhases; }
};

// Precision ratio table: std of u over the smeared shape's Cramér–Rao bound,
// 4000 seeded lines per row (the ratio known to 1/sqrt(8000) = 1.1 %), the
// finder told the smear (told_0 = 1: told 0). Counters: std_over_crb, crb_px.
void BM_SmearPrecision(benchmark::State& state) {
  const double smear = static_cast<double>(state.range(0));
  const double snr = static_cast<double>(state.range(1));
  const bool told_0 = state.range(2) != 0;
  const SmearBench b(smear, snr);
  constexpr int kTrials = 4000;
  PeakOptions opt;
  opt.profile_fit = true;
  opt.smear_px = told_0 ? 0.0 : smear;
  LineScratch scratch(b.ccd);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(b.ccd.raw_elements));
  double ratio = 0, crb = position_crb_px(b.img, b.ccd, b.cond, b.e);
  for (auto _ : state) {
    std::mt19937_64 rng(1818);
    double s1 = 0, s2 = 0;
    for (int i = 0; i < kTrials; ++i) {
      render_raw_line_from_expected(b.expected[static_cast<std::size_t>(i % SmearBench::kPhases)],
                                    b.ccd, b.cond, b.e, rng, raw);
      const double err = process_line(raw, b.ccd, {}, opt, scratch)->u_px - b.u_true(i);
      s1 += err;
      s2 += err * err;
    }
    const double mean = s1 / kTrials;
    ratio = std::sqrt(s2 / kTrials - mean * mean) / crb;
  }
  state.counters["std_over_crb"] = ratio;
  state.counters["crb_px"] = crb;
}
BENCHMARK(BM_SmearPrecision)
    ->ArgNames({"smear_px", "snr", "told_0"})
    ->ArgsProduct({{0, 2, 5, 10, 20, 30, 40}, {20, 60, 200}, {0}})
    ->Args({5, 60, 1})
    ->Args({10, 60, 1})
    ->Args({20, 60, 1})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

// Time per smeared line through process_line (the profile fit's cost).
void BM_ProcessSmearedLine(benchmark::State& state) {
  const double smear = static_cast<double>(state.range(0));
  const SmearBench b(smear, 60);
  PeakOptions opt;
  opt.profile_fit = true;
  opt.smear_px = smear;
  LineScratch scratch(b.ccd);
  std::mt19937_64 rng(7);
  std::vector<std::vector<std::uint16_t>> lines;
  for (int k = 0; k < 64; ++k) {
    lines.emplace_back(static_cast<std::size_t>(b.ccd.raw_elements));
    render_raw_line_from_expected(b.expected[static_cast<std::size_t>(k % SmearBench::kPhases)],
                                  b.ccd, b.cond, b.e, rng, lines.back());
  }
  std::size_t i = 0;
  for (auto _ : state) {
    const auto r = process_line(lines[i], b.ccd, {}, opt, scratch);
    benchmark::DoNotOptimize(r);
    i = (i + 1) % lines.size();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ProcessSmearedLine)
    ->ArgName("smear_px")
    ->Arg(0)
    ->Arg(5)
    ->Arg(20)
    ->Unit(benchmark::kMicrosecond);

// The smeared renderer (closed form, point by point) against the static one.
void BM_RenderSmearedProfile(benchmark::State& state) {
  LineImage img{1800.3, 1e5, 16.245, 3.496, 1.0, static_cast<double>(state.range(0))};
  std::vector<double> e(3648, 0.0);
  for (auto _ : state) {
    add_line_profile_e(img, e);
    benchmark::DoNotOptimize(e.data());
  }
}
BENCHMARK(BM_RenderSmearedProfile)
    ->ArgName("smear_px")
    ->Arg(0)
    ->Arg(5)
    ->Arg(20)
    ->Unit(benchmark::kMicrosecond);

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
