// StreamingStat: exact while few samples (nearest-rank p95 included), and a
// P² p95 within a stated tolerance with bounded memory beyond that.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "ypsrig/rig/engine/statistics.hpp"

namespace {

using ypsrig::rig::engine::StreamingStat;
using ypsrig::rig::procedure::Statistic;

double nearest_rank_p95(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::ceil(0.95 * double(v.size()))) - 1];
}

TEST(StreamingStat, ExactWhileFewSamples) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> g(1.0, 0.3);
  StreamingStat s;
  std::vector<double> v;
  for (int i = 0; i < 997; ++i) {
    v.push_back(std::abs(g(rng)));
    s.add(v.back());
  }
  ASSERT_TRUE(s.exact());
  double ss = 0, sum = 0;
  for (double x : v) ss += x * x, sum += x;
  EXPECT_EQ(s.value(Statistic::kP95), nearest_rank_p95(v));
  EXPECT_EQ(s.value(Statistic::kMax), *std::max_element(v.begin(), v.end()));
  EXPECT_EQ(s.value(Statistic::kMin), *std::min_element(v.begin(), v.end()));
  EXPECT_DOUBLE_EQ(s.value(Statistic::kMean), sum / double(v.size()));
  EXPECT_DOUBLE_EQ(s.value(Statistic::kRms), std::sqrt(ss / double(v.size())));
  EXPECT_EQ(s.value(Statistic::kCount), 997.0);
}

TEST(StreamingStat, NoSampleIsNaNExceptCount) {
  StreamingStat s;
  EXPECT_TRUE(std::isnan(s.value(Statistic::kMax)));
  EXPECT_TRUE(std::isnan(s.value(Statistic::kP95)));
  EXPECT_EQ(s.value(Statistic::kCount), 0.0);
}

TEST(StreamingStat, ManySamplesGiveAP2EstimateOfP95) {
  // Half-normal point errors, 100 000 samples: the P² estimate of p95 within
  // 1 % of the exact one (its known accuracy on smooth distributions is
  // ~0.1 %; 1 % leaves room and still catches a broken update).
  constexpr double kRelTolerance = 0.01;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0.0, 0.5);
  StreamingStat s;
  std::vector<double> v;
  for (int i = 0; i < 100000; ++i) {
    v.push_back(std::abs(g(rng)));
    s.add(v.back());
  }
  EXPECT_FALSE(s.exact()) << "the samples are no longer kept";
  const double exact = nearest_rank_p95(v);
  EXPECT_NEAR(s.value(Statistic::kP95), exact, kRelTolerance * exact);
  EXPECT_EQ(s.value(Statistic::kMax), *std::max_element(v.begin(), v.end()));
}

}  // namespace
