// Peak finding on smeared lines (and on the static shapes the renderer
// makes) against the Cramér–Rao bound of the shape it renders, smear
// included; the kSmeared verdict. A short CCD (512 px) keeps each Monte Carlo
// line cheap: the bound and the finder see only the image's neighbourhood.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>
#include <vector>

#include "ypsrig/solver/line_peaks.hpp"

namespace ypsrig::solver {
namespace {

constexpr std::uint64_t kSmearSeed = 180501;
// Issue 18: the position's standard deviation within 1.05x the bound.
constexpr double kMaxSmearedStdOverCrb = 1.05;
// Lines per case: the ratio's own relative standard error is 1/sqrt(2N) =
// 1.6 %, so a finder at the bound (measured 0.95..1.03) passes with a margin
// of 3 standard errors, and one 1.10x off fails by more than 3.
constexpr int kTrials = 2000;
constexpr int kSmearPhases = 10;  // sub-pixel phases cycled through

struct Case {
  const char* name;
  LineImage shape;  // u_px and electrons are set by the bench
  double snr;       // peak / background noise
  double told_smear_px;
};

struct Outcome {
  double crb = 0, std = 0, ratio = 0;
  int not_ok = 0;
};

Outcome measure(const Case& c, int trials = kTrials) {
  CcdGeometry ccd;
  ccd.effective_pixels = 512;
  ccd.raw_elements = ccd.leading_elements + 512 + 14;
  RenderConditions cond;
  cond.ambient_e_per_px_per_s = 2e4;
  const Tcd1304Electronics e;
  const double bg = (e.dark_current_e_per_s + cond.ambient_e_per_px_per_s) * cond.integration_s;
  LineImage img = c.shape;
  img.u_px = 256;
  img.electrons = 1;
  std::vector<double> unit(512, 0.0);
  add_line_profile_e(img, unit);
  img.electrons =
      c.snr * std::sqrt(pixel_variance_e2(bg, e)) / *std::max_element(unit.begin(), unit.end());
  Outcome out;
  out.crb = position_crb_px(img, ccd, cond, e);
  std::vector<std::vector<double>> expected;
  for (int k = 0; k < kSmearPhases; ++k) {
    LineImage at = img;
    at.u_px = 256 + static_cast<double>(k) / kSmearPhases;
    expected.emplace_back(512, bg);
    add_line_profile_e(at, expected.back());
  }
  std::mt19937_64 rng(kSmearSeed);
  LineScratch scratch(ccd);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(ccd.raw_elements));
  PeakOptions opt;
  opt.profile_fit = true;
  opt.smear_px = c.told_smear_px;
  double s1 = 0, s2 = 0;
  for (int i = 0; i < trials; ++i) {
    render_raw_line_from_expected(expected[static_cast<std::size_t>(i % kSmearPhases)], ccd, cond,
                                  e, rng, raw);
    const auto r = process_line(raw, ccd, {}, opt, scratch);
    if (!r || r->status != PeakStatus::kOk) ++out.not_ok;
    const double err = r->u_px - (256 + static_cast<double>(i % kSmearPhases) / kSmearPhases);
    s1 += err;
    s2 += err * err;
  }
  const double mean = s1 / trials;
  out.std = trials > 0 ? std::sqrt(s2 / trials - mean * mean) : 0.0;
  out.ratio = out.std / out.crb;
  std::cout << c.name << " smear " << c.shape.smear_px << " told " << c.told_smear_px << " snr "
            << c.snr << ": std " << out.std << " px, crb " << out.crb << " px, ratio " << out.ratio
            << "\n";
  return out;
}

// The tests' three static shapes (test_line_peaks.cpp's defocused, narrow and
// wide LEDs as line_image draws them).
const LineImage kDefocused{0, 0, 16.245, 3.496, 1.0};
const LineImage kNarrow{0, 0, 2.375, 0.0, 1.0};
const LineImage kWide{0, 0, 35.876, 19.201, 1.0};

LineImage smeared(LineImage img, double smear_px) {
  img.smear_px = smear_px;
  return img;
}

TEST(LinePeaksSmear, SmearedLinesStayWithin1_05xOfTheirBoundUpToTheMaximum) {
  for (const double smear : {0.0, 5.0, 10.0, kMaxSmearPx}) {
    const auto o = measure({"defocused", smeared(kDefocused, smear), 60, smear});
    EXPECT_LT(o.ratio, kMaxSmearedStdOverCrb) << "smear " << smear;
    EXPECT_EQ(o.not_ok, 0) << "smear " << smear;
  }
  // The smear widens the line: its bound grows (a sanity check of the bound).
  EXPECT_GT(measure({"narrow", smeared(kNarrow, 10), 60, 10}, 0).crb,
            1.2 * measure({"narrow", kNarrow, 60, 0}, 0).crb);
}

TEST(LinePeaksSmear, ToldNoSmearTheFitTakesUpASmearedLine) {
  for (const double smear : {10.0}) {
    const auto o = measure({"defocused", smeared(kDefocused, smear), 60, 0.0});
    EXPECT_LT(o.ratio, kMaxSmearedStdOverCrb) << "smear " << smear;
  }
}

// The shapes the existing precision tests found furthest from the bound
// before the profile fit: the wide flat-topped line (1.17x at every SNR,
// template mismatch) and high SNR (1.08x on the defocused line: equal
// weights under shot noise; bench/bench_lines.cpp prints that case).
TEST(LinePeaksSmear, StaticShapesStayWithin1_05xOfTheBound) {
  for (const Case& c :
       {Case{"wide", kWide, 20, 0}, Case{"wide", kWide, 200, 0}, Case{"narrow", kNarrow, 20, 0}}) {
    const auto o = measure(c);
    EXPECT_LT(o.ratio, kMaxSmearedStdOverCrb) << c.name << " snr " << c.snr;
  }
}

TEST(LinePeaksSmear, LineSmearedBeyondTheMaximumIsFlagged) {
  CcdGeometry ccd;
  RenderConditions cond;
  const Tcd1304Electronics e;
  LineImage img = smeared(kDefocused, 30.0);
  img.u_px = 1800.2;
  img.electrons = 2e5;
  std::vector<double> expected(3648, e.dark_current_e_per_s * cond.integration_s);
  add_line_profile_e(img, expected);
  std::mt19937_64 rng(kSmearSeed);
  std::vector<std::uint16_t> raw(3694);
  render_raw_line_from_expected(expected, ccd, cond, e, rng, raw);
  LineScratch scratch(ccd);
  PeakOptions opt;
  opt.profile_fit = true;
  opt.smear_px = 30.0;
  const auto flagged = process_line(raw, ccd, {}, opt, scratch).value();
  EXPECT_EQ(flagged.status, PeakStatus::kSmeared) << to_string(flagged.status);
  EXPECT_NEAR(flagged.u_px, img.u_px, 0.5);  // still measured, as every status but kNone
  opt.max_smear_px = 40.0;
  const auto accepted = process_line(raw, ccd, {}, opt, scratch).value();
  EXPECT_EQ(accepted.status, PeakStatus::kOk) << to_string(accepted.status);
  EXPECT_STREQ(to_string(PeakStatus::kSmeared), "smeared");
}

}  // namespace
}  // namespace ypsrig::solver
