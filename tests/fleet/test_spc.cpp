// SPC arithmetic (spc.hpp) on small series whose answers are worked out by
// hand here, and each Western Electric rule triggered on purpose.
#include <gtest/gtest.h>

#include <cmath>

#include "ypsrig/results/spc.hpp"

namespace ypsrig::results {
namespace {

constexpr double kExact = 1e-12;  // a few ulps on values of order 1

std::vector<SpcSample> series(const std::vector<double>& v, double lsl, double usl) {
  std::vector<SpcSample> out;
  for (double x : v) out.push_back({x, lsl, usl, x >= lsl && x <= usl, "u", "st", "t"});
  return out;
}

std::vector<int> rules_at(const SpcSummary& s, std::size_t sample) {
  std::vector<int> r;
  for (const auto& v : s.violations)
    if (v.sample == sample) r.push_back(v.rule);
  return r;
}

TEST(Spc, MeanSigmasAndCapabilityByHand) {
  // 1, 2, 3, 4, 5 against [0, 6]: mean 3, overall sigma sqrt(10/4), moving
  // ranges all 1 -> within sigma 1/1.128.
  const auto s = spc_summary(series({1, 2, 3, 4, 5}, 0, 6));
  EXPECT_EQ(s.samples, 5u);
  EXPECT_NEAR(s.mean, 3, kExact);
  EXPECT_NEAR(s.sigma_overall, std::sqrt(2.5), kExact);
  const double sw = 1 / 1.128;
  EXPECT_NEAR(s.sigma_within, sw, kExact);
  EXPECT_NEAR(s.ucl, 3 + 3 * sw, kExact);
  EXPECT_NEAR(s.cp, 6 / (6 * sw), kExact);
  EXPECT_NEAR(s.cpk, 3 / (3 * sw), kExact);
  EXPECT_NEAR(s.pp, 6 / (6 * std::sqrt(2.5)), kExact);
  EXPECT_NEAR(s.yield, 1.0, kExact);
}

TEST(Spc, OneSidedLimitsAndYield) {
  auto v = series({1, 2, 3, 9}, 0, 0);
  for (auto& x : v) x.lsl.reset(), x.usl = 4, x.pass = x.value <= 4;
  const auto s = spc_summary(v);
  EXPECT_TRUE(std::isnan(s.cp)) << "Cp needs both limits";
  EXPECT_NEAR(s.cpk, (4 - s.mean) / (3 * s.sigma_within), kExact);
  EXPECT_NEAR(s.yield, 0.75, kExact);
}

TEST(Spc, NotMeasuredCountsInYieldButNotInTheStatistics) {
  auto v = series({1, 3}, 0, 6);
  v.push_back({std::nan(""), 0.0, 6.0, false, "u", "st", "t"});
  const auto s = spc_summary(v);
  EXPECT_EQ(s.measured, 2u);
  EXPECT_NEAR(s.mean, 2, kExact);
  EXPECT_NEAR(s.yield, 2.0 / 3.0, kExact);
}

TEST(Spc, FewerThanTwoValuesLeaveSigmaUndefined) {
  const auto s = spc_summary(series({1}, 0, 6));
  EXPECT_TRUE(std::isnan(s.sigma_within));
  EXPECT_TRUE(s.violations.empty());
}

// A base series alternating around 0 (moving ranges 2 -> within sigma
// 2/1.128 ~ 1.77) with a pattern written over it after the baseline.
constexpr std::size_t kBaseline = 20;
std::vector<double> alternating(std::size_t n) {
  std::vector<double> v;
  for (std::size_t i = 0; i < n; ++i) v.push_back(i % 2 ? 1.0 : -1.0);
  return v;
}

TEST(Spc, Rule1OnePointBeyondThreeSigma) {
  auto v = alternating(40);
  v[30] = 40;
  const auto s = spc_summary(series(v, -100, 100), kBaseline);
  EXPECT_NEAR(s.center, 0, kExact);
  EXPECT_NE(rules_at(s, 30), std::vector<int>{}) << "sigma_within " << s.sigma_within;
  EXPECT_EQ(rules_at(s, 30).front(), 1);
  EXPECT_TRUE(rules_at(s, 29).empty());
}

TEST(Spc, Rule4EightOnOneSide) {
  auto v = alternating(40);
  // Small values, all above the centre, after v[20] = -1.
  for (std::size_t i = 21; i < 29; ++i) v[i] = 0.5;
  const auto s = spc_summary(series(v, -100, 100), kBaseline);
  EXPECT_TRUE(rules_at(s, 27).empty()) << "7 in a row is not yet a run";
  const auto at28 = rules_at(s, 28);
  EXPECT_NE(std::find(at28.begin(), at28.end(), 4), at28.end());
  // Without a baseline the run moves the centre it is judged against.
  EXPECT_GT(spc_summary(series(v, -100, 100)).center, s.center);
}

TEST(Spc, Rules2And3ShiftsOfTwoAndOneSigma) {
  auto v = alternating(60);
  const double sw = spc_summary(series(v, -100, 100)).sigma_within;
  // Two of three beyond 2 sigma (below), then four of five beyond 1 sigma (above).
  v[30] = -2.6 * sw, v[31] = -1.0, v[32] = -2.6 * sw;
  v[45] = 1.6 * sw, v[46] = 1.6 * sw, v[47] = -1.0, v[48] = 1.6 * sw, v[49] = 1.6 * sw;
  const auto s = spc_summary(series(v, -100, 100), kBaseline);
  EXPECT_TRUE(rules_at(s, 31).empty());
  const auto at32 = rules_at(s, 32), at49 = rules_at(s, 49);
  EXPECT_NE(std::find(at32.begin(), at32.end(), 2), at32.end());
  EXPECT_NE(std::find(at49.begin(), at49.end(), 3), at49.end());
}

TEST(Spc, JsonAndHtmlCarryTheSummaryAndTheChart) {
  auto v = alternating(20);
  v[15] = 40;
  const auto samples = series(v, -5, 5);
  const auto s = spc_summary(samples);
  const SpcQuery q{"position_error_mm", "st-1", "", std::nullopt};
  const std::string json = spc_json(q, samples, s);
  EXPECT_NE(json.find("\"cpk\""), std::string::npos);
  EXPECT_NE(json.find("\"rule\": 1"), std::string::npos);
  const std::string html = spc_html(q, samples, s);
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_NE(html.find("UCL"), std::string::npos);
  EXPECT_NE(html.find("one sample beyond 3 sigma"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos) << "self-contained, no script";
}

}  // namespace
}  // namespace ypsrig::results
