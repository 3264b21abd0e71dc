// Line processing on rendered lines: precision against the Cramér–Rao bound,
// bias across the sub-pixel phase, each verdict, the exposure helper.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <iostream>
#include <random>

#include "ypsrig/solver/line_peaks.hpp"
#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::solver {
namespace {

constexpr std::uint64_t kSeed = 77001;
// The requirement: standard deviation within 1.2x the bound.
constexpr double kMaxStdOverCrb = 1.2;
// The requirement on systematic bias.
constexpr double kMaxBiasPx = 0.01;
constexpr int kLinesPerSnr = 600;  // std known to ~3 % (1/sqrt(2N))
constexpr int kPhases = 10;

struct Bench {
  Sensor sensor = paper_prototype_sensor();
  CcdGeometry ccd = sensor.ccd;
  RenderConditions conditions;
  Tcd1304Electronics electronics;
  LineImage image;

  Bench() {
    const LineEmitter led{Vec3(30, -20, 1500), 5e7, 5.0};
    image = *line_image(sensor.units[0], ccd, led, conditions);
  }
  // Background noise (ADU) and the peak height (ADU) of image.
  double noise_adu() const {
    const double bg = electronics.dark_current_e_per_s * conditions.integration_s +
                      conditions.ambient_e_per_px_per_s * conditions.integration_s;
    return std::sqrt(pixel_variance_e2(bg, electronics)) / electronics.gain_e_per_adu;
  }
  double peak_adu(const LineImage& img) const {
    std::vector<double> e(static_cast<std::size_t>(ccd.effective_pixels), 0.0);
    add_line_profile_e(img, e);
    return *std::max_element(e.begin(), e.end()) / electronics.gain_e_per_adu;
  }
  // Scales the image's electrons to reach snr (peak / background noise).
  LineImage at_snr(double snr) const {
    LineImage img = image;
    img.electrons *= snr * noise_adu() / peak_adu(image);
    return img;
  }
  std::vector<double> expected(const LineImage& img) const {
    std::vector<double> e(static_cast<std::size_t>(ccd.effective_pixels),
                          (electronics.dark_current_e_per_s + conditions.ambient_e_per_px_per_s) *
                              conditions.integration_s);
    add_line_profile_e(img, e);
    return e;
  }
};

struct Stats {
  double mean_err = 0, std = 0, max_phase_bias = 0;
};

constexpr std::array<PeakMethod, 3> kMethods{PeakMethod::kMatchedFilter, PeakMethod::kGaussianFit,
                                             PeakMethod::kCentroid};

// Renders lines at kPhases sub-pixel phases and runs every method on each.
std::array<Stats, 3> monte_carlo(const Bench& b, const LineImage& base, int lines,
                                 std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  LineScratch scratch(b.ccd);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(b.ccd.raw_elements));
  std::vector<std::vector<double>> expected;
  for (int k = 0; k < kPhases; ++k) {
    LineImage img = base;
    img.u_px = std::floor(base.u_px) + static_cast<double>(k) / kPhases;
    expected.push_back(b.expected(img));
  }
  std::array<double, 3> s1{}, s2{};
  for (int i = 0; i < lines; ++i) {
    const double u_true = std::floor(base.u_px) + static_cast<double>(i % kPhases) / kPhases;
    render_raw_line_from_expected(expected[static_cast<std::size_t>(i % kPhases)], b.ccd,
                                  b.conditions, b.electronics, rng, raw);
    for (std::size_t m = 0; m < kMethods.size(); ++m) {
      PeakOptions opt;
      opt.method = kMethods[m];
      const auto r = process_line(raw, b.ccd, {}, opt, scratch);
      EXPECT_TRUE(r.has_value());
      const double err = r->u_px - u_true;
      s1[m] += err;
      s2[m] += err * err;
    }
  }
  std::array<Stats, 3> st{};
  for (std::size_t m = 0; m < kMethods.size(); ++m) {
    st[m].mean_err = s1[m] / lines;
    st[m].std = std::sqrt(s2[m] / lines - st[m].mean_err * st[m].mean_err);
  }
  return st;
}

// Systematic error on the noise-free line at each sub-pixel phase.
double max_phase_bias(const Bench& b, const LineImage& base, PeakMethod method) {
  PeakOptions opt;
  opt.method = method;
  double worst = 0;
  for (int k = 0; k < 20; ++k) {
    LineImage img = base;
    img.u_px = std::floor(base.u_px) + k / 20.0;
    auto e = b.expected(img);
    std::vector<float> sig(e.size());
    const double dark = b.electronics.dark_current_e_per_s * b.conditions.integration_s;
    for (std::size_t j = 0; j < e.size(); ++j)
      sig[j] = static_cast<float>((e[j] - dark) / b.electronics.gain_e_per_adu);
    const auto r = find_peak(sig, opt);
    worst = std::max(worst, std::abs(r.u_px - img.u_px));
  }
  return worst;
}

TEST(LinePeaks, PrecisionNearTheCramerRaoBoundAtThreeSnrs) {
  const Bench b;
  for (const double snr : {20.0, 60.0, 200.0}) {
    const LineImage img = b.at_snr(snr);
    const double crb = position_crb_px(img, b.ccd, b.conditions, b.electronics);
    const auto stats = monte_carlo(b, img, kLinesPerSnr, kSeed + static_cast<int>(snr));
    for (std::size_t k = 0; k < kMethods.size(); ++k) {
      const PeakMethod m = kMethods[k];
      const Stats& st = stats[k];
      const double bias = max_phase_bias(b, img, m);
      std::cout << "snr " << snr << " " << to_string(m) << ": std " << st.std << " px, crb " << crb
                << " px, ratio " << st.std / crb << ", mean err " << st.mean_err
                << ", noise-free phase bias " << bias << "\n";
      if (m == PeakOptions{}.method) {
        EXPECT_LT(st.std / crb, kMaxStdOverCrb) << "snr " << snr;
        EXPECT_LT(bias, kMaxBiasPx) << "snr " << snr;
        EXPECT_LT(std::abs(st.mean_err), kMaxBiasPx) << "snr " << snr;
      }
    }
  }
}

// Verdicts on lines the renderer draws through the sensor model.
struct Scene {
  Sensor sensor = paper_prototype_sensor();
  RenderConditions conditions;
  Tcd1304Electronics electronics;
  std::vector<LineEmitter> leds{LineEmitter{Vec3(30, -20, 2000), 5e7, 5.0}};
  std::uint64_t seed = kSeed;

  PeakResult peak(PeakMethod method = PeakMethod::kMatchedFilter) const {
    std::mt19937_64 rng(seed);
    const auto raw =
        render_raw_line(sensor.units[0], sensor.ccd, leds, conditions, electronics, rng);
    LineScratch scratch(sensor.ccd);
    PeakOptions opt;
    opt.method = method;
    return process_line(raw, sensor.ccd, {}, opt, scratch).value();
  }
  double u_true(std::size_t led = 0) const {
    return line_image(sensor.units[0], sensor.ccd, leds[led], conditions)->u_px;
  }
};

// Several tenths of a pixel: a verdict test checks the choice of peak, not precision.
constexpr double kChosenPeakTolPx = 0.5;

TEST(LineVerdicts, NormalLineIsOk) {
  const Scene s;
  const auto r = s.peak();
  EXPECT_EQ(r.status, PeakStatus::kOk) << to_string(r.status);
  EXPECT_EQ(r.n_candidates, 1);
  EXPECT_NEAR(r.u_px, s.u_true(), kChosenPeakTolPx);
  EXPECT_GT(r.width_px, 5.0);
  EXPECT_LT(r.width_px, 20.0);
}

TEST(LineVerdicts, DarkLineHasNoPeak) {
  Scene s;
  s.leds.clear();
  const auto r = s.peak();
  EXPECT_EQ(r.status, PeakStatus::kNone) << to_string(r.status);
  EXPECT_TRUE(std::isnan(r.u_px));
}

TEST(LineVerdicts, FaintLedIsTooDim) {
  Scene s;
  s.leds[0].intensity_e_per_s = 2e6;  // peak ~ 12 x the background noise
  const auto r = s.peak();
  EXPECT_EQ(r.status, PeakStatus::kTooDim) << to_string(r.status) << " snr " << r.snr;
  EXPECT_GT(r.snr, PeakOptions{}.detect_snr);
  EXPECT_LT(r.snr, PeakOptions{}.min_snr);
  EXPECT_NEAR(r.u_px, s.u_true(), kChosenPeakTolPx);
}

TEST(LineVerdicts, OverexposedLineIsSaturated) {
  Scene s;
  s.conditions.integration_s = 0.2;
  const auto r = s.peak();
  EXPECT_EQ(r.status, PeakStatus::kSaturated) << to_string(r.status);
}

TEST(LineVerdicts, SecondLedGivesMultipleAndTheBrighterIsChosen) {
  Scene s;
  s.leds.push_back(LineEmitter{Vec3(30, 200, 2000), 2.5e7, 5.0});
  const auto r = s.peak();
  EXPECT_EQ(r.status, PeakStatus::kMultiple) << to_string(r.status);
  EXPECT_EQ(r.n_candidates, 2);
  EXPECT_NEAR(r.u_px, s.u_true(0), kChosenPeakTolPx);
  EXPECT_NEAR(r.second_u_px, s.u_true(1), 3.0);
}

TEST(LineVerdicts, StrayReflectionGivesMultipleAndTheDirectImageIsChosen) {
  Scene s;
  s.conditions.stray = Reflection{0.3, -80.0, 3.0};
  const auto r = s.peak();
  EXPECT_EQ(r.status, PeakStatus::kMultiple) << to_string(r.status);
  EXPECT_NEAR(r.u_px, s.u_true(), kChosenPeakTolPx);
  EXPECT_NEAR(r.second_u_px, s.u_true() - 80.0, 5.0);
}

TEST(LineVerdicts, CloseDefocusedLedIsTooWide) {
  Scene s;
  s.leds[0].p_body_mm = Vec3(0, 0, 300);
  s.conditions.integration_s = 0.002;
  const auto r = s.peak();
  EXPECT_EQ(r.status, PeakStatus::kTooWide) << to_string(r.status) << " width " << r.width_px;
  EXPECT_GT(r.width_px, PeakOptions{}.max_width_px);
}

TEST(LineVerdicts, ImageRunningOffTheCcdEndIsClipped) {
  Scene s;
  // Unit 0 measures along body +Y: y = -f (Y + c) / (Z - h); put y at the
  // inner end (u ~ 1 px) so half the image is off the CCD.
  const double f = 38.0, c = 55.4, Z = 2038.0;
  const double y_end = s.sensor.ccd.y_from_u(1.0);
  s.leds[0].p_body_mm = Vec3(0, -y_end * (Z - f) / f - c, Z);
  ASSERT_NEAR(s.u_true(), 1.0, 0.01);
  const auto r = s.peak();
  EXPECT_EQ(r.status, PeakStatus::kClipped) << to_string(r.status);
}

TEST(Exposure, OneTrialBringsThePeakToTheTarget) {
  Scene s;
  s.conditions.integration_s = 0.002;
  const auto trial = s.peak();
  ASSERT_EQ(trial.status, PeakStatus::kOk) << to_string(trial.status);
  ExposureOptions opt;
  opt.full_scale_adu = s.electronics.saturation_adu();
  const auto advice = suggest_integration(trial, s.conditions.integration_s, opt);
  EXPECT_TRUE(advice.from_measurement);
  s.conditions.integration_s = advice.integration_s;
  s.seed += 1;
  const auto after = s.peak();
  // Noise on the trial's peak estimate (a few % at this SNR) is the tolerance.
  constexpr double kTargetRelTol = 0.05;
  EXPECT_NEAR((after.amplitude + after.background) / opt.full_scale_adu, opt.target_fraction,
              kTargetRelTol * opt.target_fraction);
}

TEST(Exposure, SaturatedTrialShortensAndAsksForARetake) {
  Scene s;
  s.conditions.integration_s = 0.2;
  const auto trial = s.peak();
  ASSERT_EQ(trial.status, PeakStatus::kSaturated);
  const auto advice = suggest_integration(trial, s.conditions.integration_s);
  EXPECT_FALSE(advice.from_measurement);
  EXPECT_LT(advice.integration_s, s.conditions.integration_s);
  EXPECT_GE(advice.integration_s, ExposureOptions{}.min_s);
}

}  // namespace
}  // namespace ypsrig::solver
