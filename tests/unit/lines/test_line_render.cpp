// The optical renderer: determinism, photometry, line-image width, layout of
// the raw line (inversion, shielded and dummy elements), saturation, and the
// pixel noise statistics of both noise paths (one Gaussian; exact Poisson).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <numeric>
#include <random>

#include "ypsrig/solver/line_render.hpp"
#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::solver {
namespace {

constexpr std::uint64_t kRenderSeed = 20261212;
// Closed-form profile vs its total: quadrature and erf round-off only.
constexpr double kProfileSumRelTol = 1e-6;

struct RenderScene {
  Sensor sensor = paper_prototype_sensor();
  RenderConditions conditions;
  Tcd1304Electronics electronics;
  std::vector<LineEmitter> leds{LineEmitter{Vec3(30, -20, 2000), 5e7, 5.0}};
};

TEST(LineRender, SameSeedGivesBitIdenticalLines) {
  RenderScene s;
  s.electronics.prnu_rms = 0.01;
  s.conditions.stray = Reflection{};
  std::mt19937_64 a(kRenderSeed), b(kRenderSeed), c(kRenderSeed + 1);
  const auto la =
      render_raw_line(s.sensor.units[0], s.sensor.ccd, s.leds, s.conditions, s.electronics, a);
  const auto lb =
      render_raw_line(s.sensor.units[0], s.sensor.ccd, s.leds, s.conditions, s.electronics, b);
  const auto lc =
      render_raw_line(s.sensor.units[0], s.sensor.ccd, s.leds, s.conditions, s.electronics, c);
  ASSERT_EQ(la.size(), 3694u);
  EXPECT_EQ(la, lb);
  EXPECT_NE(la, lc);
}

// Normals drawn ahead (line_noise_normals, as the simulator's idle workers
// do) give the line drawn here, bit for bit, on the single-Gaussian path;
// a line that takes the exact path somewhere (a bright image clipped at full
// well) draws its own stream and ignores them.
TEST(LineRender, NormalsDrawnAheadGiveTheSameLine) {
  RenderScene s;
  const CcdGeometry& ccd = s.sensor.ccd;
  const auto n = static_cast<std::size_t>(ccd.raw_elements);
  for (double led_e_per_s : {5e7, 5e10}) {
    SCOPED_TRACE(led_e_per_s);
    s.leds[0].intensity_e_per_s = led_e_per_s;
    const auto expected =
        expected_electrons(s.sensor.units[0], ccd, s.leds, s.conditions, s.electronics);
    const double peak = *std::max_element(expected.begin(), expected.end());
    if (led_e_per_s > 1e9) {
      ASSERT_GT(peak, s.electronics.full_well_e) << "the bright line takes the exact path";
    } else {
      ASSERT_LT(peak, 0.9 * s.electronics.full_well_e) << "the sim's line: single Gaussian";
    }
    for (std::uint64_t seed : {kRenderSeed, kRenderSeed + 1}) {
      std::vector<std::uint16_t> here(n), ahead(n);
      render_raw_line_from_expected(expected, ccd, s.conditions, s.electronics, seed, here);
      std::vector<double> z(n);
      line_noise_normals(seed, z);
      render_raw_line_from_expected(expected, ccd, s.conditions, s.electronics, seed, ahead, z);
      EXPECT_EQ(ahead, here) << "seed " << seed;
    }
  }
  // The normals are the line's noise: other normals, another line.
  const auto expected =
      expected_electrons(s.sensor.units[0], ccd, {}, s.conditions, s.electronics);
  std::vector<std::uint16_t> here(n), other(n);
  render_raw_line_from_expected(expected, ccd, s.conditions, s.electronics, kRenderSeed, here);
  std::vector<double> z(n);
  line_noise_normals(kRenderSeed + 7, z);
  render_raw_line_from_expected(expected, ccd, s.conditions, s.electronics, kRenderSeed, other, z);
  EXPECT_NE(other, here);
}

TEST(LineRender, ProfileHoldsAllElectronsOfTheImage) {
  RenderScene s;
  const auto img = line_image(s.sensor.units[1], s.sensor.ccd, s.leds[0], s.conditions);
  ASSERT_TRUE(img);
  std::vector<double> e(3648, 0.0);
  add_line_profile_e(*img, e);
  const double sum = std::accumulate(e.begin(), e.end(), 0.0);
  EXPECT_NEAR(sum, img->electrons, kProfileSumRelTol * img->electrons);
  // Centroid of the noise-free profile is the projected centre (symmetric kernel).
  double m1 = 0;
  for (std::size_t j = 0; j < e.size(); ++j) m1 += static_cast<double>(j) * e[j];
  EXPECT_NEAR(m1 / sum, img->u_px, 1e-6);
}

// ---- exposure smear: moments of the smeared profile ----

// Central moments of a profile (px): total, centroid, variance.
struct ProfileMoments {
  double sum = 0, mean = 0, var = 0;
};
ProfileMoments profile_moments(const std::vector<double>& e) {
  ProfileMoments m;
  for (std::size_t j = 0; j < e.size(); ++j) {
    m.sum += e[j];
    m.mean += static_cast<double>(j) * e[j];
  }
  m.mean /= m.sum;
  for (std::size_t j = 0; j < e.size(); ++j) {
    const double d = static_cast<double>(j) - m.mean;
    m.var += d * d * e[j] / m.sum;
  }
  return m;
}

std::vector<double> profile(const LineImage& img) {
  std::vector<double> e(3648, 0.0);
  add_line_profile_e(img, e);
  return e;
}

// The smear's moments are exact in closed form; what is left is the erf and
// quadrature round-off and the pixel-sampling alias (~3e-9 px² at 1 px PSF).
constexpr double kSmearMomentTolPx = 1e-6;
constexpr double kSmearVarianceTolPx2 = 1e-5;

TEST(LineRenderSmear, CentroidStaysAndSecondMomentGrowsByLSquaredOverTwelve) {
  // Focused, defocused, strongly blurred, and a point image without blur.
  const std::array<LineImage, 4> shapes{
      LineImage{1800.3, 1e5, 16.2, 3.5, 1.0}, LineImage{1800.7, 1e5, 2.4, 0.0, 1.0},
      LineImage{1800.1, 1e5, 35.9, 19.2, 1.0}, LineImage{1800.5, 1e5, 0.0, 0.0, 1.7}};
  for (const auto& still : shapes) {
    const ProfileMoments m0 = profile_moments(profile(still));
    for (const double smear : {0.01, 0.5, 3.0, -7.0, 20.0, 60.0}) {
      SCOPED_TRACE(testing::Message() << "width " << still.emitter_width_px << " blur "
                                      << still.blur_px << " smear " << smear);
      LineImage moving = still;
      moving.smear_px = smear;
      const ProfileMoments m = profile_moments(profile(moving));
      EXPECT_NEAR(m.sum, still.electrons, kProfileSumRelTol * still.electrons);
      // u_px is the mean of the start and end centres: the centroid.
      EXPECT_NEAR(m.mean, still.u_px, kSmearMomentTolPx);
      EXPECT_NEAR(m.var - m0.var, smear * smear / 12.0, kSmearVarianceTolPx2);
    }
  }
}

TEST(LineRenderSmear, ClosedFormMatchesTheMeanOfShiftedStaticProfiles) {
  // An independent check of the two-box closed form: the exposure as 4000
  // sub-steps of the static profile (midpoint rule, error ~ L² f''/(24 K²)).
  constexpr int kSubSteps = 4000;
  constexpr double kSubStepTolRel = 1e-5;  // of the peak pixel
  const LineImage still{1800.3, 1e5, 16.2, 3.5, 1.0};
  for (const double smear : {0.3, 6.0, 25.0}) {
    LineImage moving = still;
    moving.smear_px = smear;
    const auto closed = profile(moving);
    std::vector<double> stepped(closed.size(), 0.0);
    LineImage sub = still;
    sub.electrons = still.electrons / kSubSteps;
    for (int k = 0; k < kSubSteps; ++k) {
      sub.u_px = still.u_px + smear * ((k + 0.5) / kSubSteps - 0.5);
      add_line_profile_e(sub, stepped);
    }
    const double peak = *std::max_element(closed.begin(), closed.end());
    for (std::size_t j = 0; j < closed.size(); ++j)
      ASSERT_NEAR(closed[j], stepped[j], kSubStepTolRel * peak)
          << "pixel " << j << " smear " << smear;
  }
}

TEST(LineRenderSmear, ZeroSmearIsTheStaticPathAndTinySmearIsDrawnStatic) {
  const LineImage still{1800.3, 1e5, 16.2, 3.5, 1.0};
  LineImage tiny = still;
  tiny.smear_px = 0.5 * kMinSmearPx;
  EXPECT_EQ(profile(still), profile(tiny));
}

TEST(LineRenderSmear, MovingEmitterSmearsBetweenItsStartAndEndProjections) {
  RenderScene s;
  s.conditions.integration_s = 0.01;
  LineEmitter led = s.leds[0];
  led.v_body_mm_per_s = Vec3(0, 300, 0);  // 3 mm per exposure along unit 0's e_y
  const auto img = line_image(s.sensor.units[0], s.sensor.ccd, led, s.conditions);
  ASSERT_TRUE(img);
  LineEmitter at = led;
  at.v_body_mm_per_s = Vec3::Zero();
  at.p_body_mm = led.p_body_mm - 0.5 * s.conditions.integration_s * led.v_body_mm_per_s;
  const double u_start = line_image(s.sensor.units[0], s.sensor.ccd, at, s.conditions)->u_px;
  at.p_body_mm = led.p_body_mm + 0.5 * s.conditions.integration_s * led.v_body_mm_per_s;
  const double u_end = line_image(s.sensor.units[0], s.sensor.ccd, at, s.conditions)->u_px;
  EXPECT_NEAR(img->u_px, 0.5 * (u_start + u_end), 1e-9);
  EXPECT_NEAR(img->smear_px, u_end - u_start, 1e-9);
  EXPECT_GT(std::abs(img->smear_px), 5.0);  // 3 mm at 2 m through f = 38: ~7 px
  const ProfileMoments m = profile_moments(profile(*img));
  EXPECT_NEAR(m.mean, 0.5 * (u_start + u_end), kSmearMomentTolPx);
  // The static image and brightness are those at mid-exposure.
  const auto mid = line_image(s.sensor.units[0], s.sensor.ccd, s.leds[0], s.conditions);
  EXPECT_DOUBLE_EQ(img->electrons, mid->electrons);
  EXPECT_EQ(mid->smear_px, 0.0);
}

TEST(LineRender, InFocusImageIsEmitterSizedAndDefocusWidens) {
  RenderScene s;
  s.leds[0].p_body_mm = Vec3(0, 0, s.conditions.optics.focus_distance_mm + 38.0);
  const auto focused = line_image(s.sensor.units[0], s.sensor.ccd, s.leds[0], s.conditions);
  ASSERT_TRUE(focused);
  // At the focus distance the box blur vanishes; the image is s·f/D wide.
  EXPECT_LT(focused->blur_px, 0.1);
  EXPECT_NEAR(focused->emitter_width_px, 5.0 * 38.0 / 2000.0 / 0.008, 0.1);
  s.leds[0].p_body_mm = Vec3(0, 0, 600);
  const auto near = line_image(s.sensor.units[0], s.sensor.ccd, s.leds[0], s.conditions);
  ASSERT_TRUE(near);
  EXPECT_GT(near->blur_px, 10.0);
  // Inverse square: 600 mm is (2000/600)^2 brighter, less the obliquity.
  EXPECT_GT(near->electrons, 8.0 * focused->electrons);
}

TEST(LineRender, RawLayoutInvertsLightAndKeepsShieldedDark) {
  RenderScene s;
  s.conditions.integration_s = 0.05;
  std::mt19937_64 rng(kRenderSeed);
  const auto raw =
      render_raw_line(s.sensor.units[0], s.sensor.ccd, s.leds, s.conditions, s.electronics, rng);
  const auto img = line_image(s.sensor.units[0], s.sensor.ccd, s.leds[0], s.conditions);
  ASSERT_TRUE(img);
  const auto peak_el = static_cast<std::size_t>(32 + std::lround(img->u_px));
  const double dark_adu = s.electronics.dark_current_e_per_s * s.conditions.integration_s /
                          s.electronics.gain_e_per_adu;
  // Light lowers the count.
  EXPECT_LT(raw[peak_el], s.electronics.dark_level_adu - 1000);
  // Shielded elements carry the dark signal: mean below the dummy level by dark_adu.
  double shielded = 0, dummy = 0;
  for (int i = 16; i <= 27; ++i) shielded += raw[static_cast<std::size_t>(i)] / 12.0;
  for (int i = 0; i < 16; ++i) dummy += raw[static_cast<std::size_t>(i)] / 16.0;
  const double read_adu = s.electronics.read_noise_e / s.electronics.gain_e_per_adu;
  EXPECT_NEAR(dummy - shielded, dark_adu, 5 * read_adu / std::sqrt(6.0));
}

TEST(LineRender, BrightImageSaturatesFlatAtFullWell) {
  RenderScene s;
  s.conditions.integration_s = 0.5;
  std::mt19937_64 rng(kRenderSeed);
  const auto raw =
      render_raw_line(s.sensor.units[0], s.sensor.ccd, s.leds, s.conditions, s.electronics, rng);
  const auto lowest = *std::min_element(raw.begin(), raw.end());
  const double floor_adu = s.electronics.dark_level_adu - s.electronics.saturation_adu();
  // The flat top sits at the full-well count, within read noise.
  EXPECT_NEAR(lowest, floor_adu, 5 * s.electronics.read_noise_e / s.electronics.gain_e_per_adu);
  const auto at_floor = std::count_if(raw.begin(), raw.end(), [&](std::uint16_t v) {
    return v < floor_adu + 3 * s.electronics.read_noise_e / s.electronics.gain_e_per_adu;
  });
  EXPECT_GE(at_floor, 5);
}

TEST(LineRender, LinearUnitModelsRenderLikeThePhysicalUnit) {
  RenderScene s;
  const auto& phys = s.sensor.units[2];
  const UnitModel dlt = UnitModel::from_dlt7(phys.linear());
  const auto a = line_image(phys, s.sensor.ccd, s.leds[0], s.conditions);
  const auto b = line_image(dlt, s.sensor.ccd, s.leds[0], s.conditions);
  ASSERT_TRUE(a && b);
  // Same projection; depth, range and f recovered from the dlt7 to well below 1 %.
  EXPECT_NEAR(b->u_px, a->u_px, 1e-6);
  EXPECT_NEAR(b->emitter_width_px, a->emitter_width_px, 0.01 * a->emitter_width_px);
  EXPECT_NEAR(b->electrons, a->electrons, 0.01 * a->electrons);
}

TEST(LineRender, FixedPatternBelongsToTheChipNotTheFrame) {
  RenderScene s;
  s.electronics.prnu_rms = 0.02;
  const auto one =
      expected_electrons(s.sensor.units[0], s.sensor.ccd, s.leds, s.conditions, s.electronics);
  const auto again =
      expected_electrons(s.sensor.units[0], s.sensor.ccd, s.leds, s.conditions, s.electronics);
  // The chip's pattern computed once gives the same expected electrons.
  const FixedPattern chip = fixed_pattern(s.sensor.ccd, s.electronics);
  EXPECT_EQ(one, expected_electrons(s.sensor.units[0], s.sensor.ccd, s.leds, s.conditions,
                                    s.electronics, chip));
  s.electronics.fixed_pattern_seed += 1;
  const auto other_chip =
      expected_electrons(s.sensor.units[0], s.sensor.ccd, s.leds, s.conditions, s.electronics);
  EXPECT_EQ(one, again);
  EXPECT_NE(one, other_chip);
}

// ---- pixel noise: mean, variance (and skewness) of rendered pixels ----

// Lines rendered per statistic; every effective pixel of a flat line is a
// sample: 200 x 3648 = 729 600 samples.
constexpr int kNoiseLines = 200;
// Allowed deviation of a sample moment, in its standard errors (the
// standard errors below come from the sample count): a false failure has
// probability < 1e-6 per check, and the seeds are fixed.
constexpr double kMomentSigmas = 5.0;

struct Moments {
  double n = 0, mean = 0, var = 0, m3 = 0;  // electrons, e², e³ (central)
};

// Renders kNoiseLines lines of constant expected charge mean_e on every
// effective pixel and returns the moments of the pixels' charge read back
// from the counts, (dark level - raw) * gain.
Moments pixel_moments(double mean_e, const Tcd1304Electronics& e, std::uint64_t seed) {
  const CcdGeometry ccd = CcdGeometry::tcd1304();
  const std::vector<double> expected(static_cast<std::size_t>(ccd.effective_pixels), mean_e);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(ccd.raw_elements));
  std::mt19937_64 rng(seed);
  std::vector<double> x;
  for (int l = 0; l < kNoiseLines; ++l) {
    render_raw_line_from_expected(expected, ccd, RenderConditions{}, e, rng, raw);
    for (int j = 0; j < ccd.effective_pixels; ++j)
      x.push_back((e.dark_level_adu - raw[static_cast<std::size_t>(ccd.leading_elements + j)]) *
                  e.gain_e_per_adu);
  }
  Moments m;
  m.n = static_cast<double>(x.size());
  m.mean = std::accumulate(x.begin(), x.end(), 0.0) / m.n;
  for (double v : x) {
    const double d = v - m.mean;
    m.var += d * d / m.n;
    m.m3 += d * d * d / m.n;
  }
  return m;
}

// Standard errors of the sample mean, variance and third central moment of
// n samples of a near-Gaussian variable of variance var (mu4 = 3 var², mu6 =
// 15 var³; the excess kurtosis of shot noise, 1/m at most, is negligible).
double se_mean(double var, double n) {
  return std::sqrt(var / n);
}
double se_var(double var, double n) {
  return var * std::sqrt(2.0 / n);
}
double se_m3(double var, double n) {
  return std::sqrt(15.0 * var * var * var / n);
}

TEST(LineRenderNoise, GaussianPathHasShotPlusReadVariance) {
  // sim.yaml's levels: read noise 60 e-, background ~100 e- and a bright
  // pixel of 10 000 e-: skewness <= 0.0064, the single-Gaussian path.
  Tcd1304Electronics e;
  for (double m_e : {100.0, 10000.0}) {
    SCOPED_TRACE(m_e);
    const Moments m = pixel_moments(m_e, e, kRenderSeed);
    const double var = pixel_variance_e2(m_e, e);  // m + r² + gain²/12
    EXPECT_NEAR(m.mean, m_e, kMomentSigmas * se_mean(var, m.n));
    EXPECT_NEAR(m.var, var, kMomentSigmas * se_var(var, m.n));
    // Its skewness m / var^1.5 is within the bound the path is chosen by.
    EXPECT_LE(m_e / std::pow(var, 1.5), kMaxNoiseSkewness);
  }
}

TEST(LineRenderNoise, ExactPathIsPoissonWhereTheGaussianWouldBeTooSymmetric) {
  // Read noise 2 e- and 20 e-: skewness 0.17, far above the bound, so the
  // exact path draws Poisson shot noise; its third central moment is the
  // mean (a Gaussian's would be 0).
  Tcd1304Electronics e;
  e.read_noise_e = 2.0;
  const double m_e = 20.0;
  ASSERT_GT(m_e / std::pow(m_e + e.read_noise_e * e.read_noise_e, 1.5), kMaxNoiseSkewness);
  const Moments m = pixel_moments(m_e, e, kRenderSeed + 1);
  const double var = pixel_variance_e2(m_e, e);
  EXPECT_NEAR(m.mean, m_e, kMomentSigmas * se_mean(var, m.n));
  EXPECT_NEAR(m.var, var, kMomentSigmas * se_var(var, m.n));
  EXPECT_NEAR(m.m3, m_e, kMomentSigmas * se_m3(var, m.n));
  EXPECT_GT(m.m3, kMomentSigmas * se_m3(var, m.n));  // distinguishable from a Gaussian
}

TEST(LineRenderNoise, ExactPathClipsTheSignalAtFullWellBeforeTheReadNoise) {
  // Expected charge at full well: the signal is clipped, so the mean read
  // back is E[min(S, fw)] = fw - sqrt(fw / 2 pi) (S ~ N(fw, fw)), not fw
  // (what one unclipped Gaussian N(m, m + r²) would give).
  Tcd1304Electronics e;
  const double fw = e.full_well_e;
  const Moments m = pixel_moments(fw, e, kRenderSeed + 2);
  const double clipped_mean = fw - std::sqrt(fw) / std::sqrt(2.0 * std::numbers::pi);
  const double var = pixel_variance_e2(fw, e);  // an upper bound of the clipped variance
  EXPECT_NEAR(m.mean, clipped_mean, kMomentSigmas * se_mean(var, m.n));
}

TEST(LineRender, RejectsIntegrationBelowTheSensorMinimum) {
  RenderScene s;
  s.conditions.integration_s = 5e-6;
  const auto ok = validate_render_inputs(s.sensor.ccd, s.conditions, s.electronics);
  ASSERT_FALSE(ok);
  EXPECT_NE(ok.error().message.find("10 µs"), std::string::npos);
}

}  // namespace
}  // namespace ypsrig::solver
