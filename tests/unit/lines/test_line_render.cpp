// The optical renderer: determinism, photometry, line-image width, layout of
// the raw line (inversion, shielded and dummy elements), saturation.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "ypsrig/solver/line_render.hpp"
#include "ypsrig/solver/sensor.hpp"

namespace ypsrig::solver {
namespace {

constexpr std::uint64_t kSeed = 20261212;
// Closed-form profile vs its total: quadrature and erf round-off only.
constexpr double kProfileSumRelTol = 1e-6;

struct Scene {
  Sensor sensor = paper_prototype_sensor();
  RenderConditions conditions;
  Tcd1304Electronics electronics;
  std::vector<LineEmitter> leds{LineEmitter{Vec3(30, -20, 2000), 5e7, 5.0}};
};

TEST(LineRender, SameSeedGivesBitIdenticalLines) {
  Scene s;
  s.electronics.prnu_rms = 0.01;
  s.conditions.stray = Reflection{};
  std::mt19937_64 a(kSeed), b(kSeed), c(kSeed + 1);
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

TEST(LineRender, ProfileHoldsAllElectronsOfTheImage) {
  Scene s;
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

TEST(LineRender, InFocusImageIsEmitterSizedAndDefocusWidens) {
  Scene s;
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
  Scene s;
  s.conditions.integration_s = 0.05;
  std::mt19937_64 rng(kSeed);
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
  Scene s;
  s.conditions.integration_s = 0.5;
  std::mt19937_64 rng(kSeed);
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

TEST(LineRender, RejectsIntegrationBelowTheSensorMinimum) {
  Scene s;
  s.conditions.integration_s = 5e-6;
  const auto ok = validate_render_inputs(s.sensor.ccd, s.conditions, s.electronics);
  ASSERT_FALSE(ok);
  EXPECT_NE(ok.error().message.find("10 µs"), std::string::npos);
}

}  // namespace
}  // namespace ypsrig::solver
