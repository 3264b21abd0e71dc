// Limit evaluation: PASS / FAIL and the marginal flag at every kind of bound.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ypsrig/rig/procedure/limits.hpp"

namespace ypsrig::rig::procedure {
namespace {

Limits max_limit(double max, double marginal = 0) {
  Limits l;
  l.max = max;
  l.marginal = marginal;
  return l;
}

TEST(Limits, MaxPassesAtAndBelowTheBound) {
  EXPECT_TRUE(evaluate(max_limit(3.0), 2.0).pass);
  EXPECT_TRUE(evaluate(max_limit(3.0), 3.0).pass);
  EXPECT_FALSE(evaluate(max_limit(3.0), 3.0001).pass);
}

TEST(Limits, MaxMarginalBandIsInsideTheBound) {
  const Limits l = max_limit(3.0, 1.5);
  EXPECT_FALSE(evaluate(l, 1.4).marginal);
  EXPECT_TRUE(evaluate(l, 1.6).marginal);
  EXPECT_TRUE(evaluate(l, 3.0).pass);
  EXPECT_TRUE(evaluate(l, 3.0).marginal);
  const Verdict fail = evaluate(l, 3.1);
  EXPECT_FALSE(fail.pass);
  EXPECT_FALSE(fail.marginal) << "a failure is never also marginal";
}

TEST(Limits, MinAndItsBand) {
  Limits l;
  l.min = 3;
  l.marginal = 1;
  EXPECT_FALSE(evaluate(l, 2.9).pass);
  EXPECT_TRUE(evaluate(l, 3.5).marginal);
  EXPECT_FALSE(evaluate(l, 4.5).marginal);
  EXPECT_TRUE(evaluate(l, 4.5).pass);
}

TEST(Limits, RangeIsMarginalNearEitherEnd) {
  Limits l;
  l.min = -1;
  l.max = 1;
  l.marginal = 0.25;
  EXPECT_TRUE(evaluate(l, -0.9).marginal);
  EXPECT_TRUE(evaluate(l, 0.9).marginal);
  EXPECT_FALSE(evaluate(l, 0.0).marginal);
  EXPECT_FALSE(evaluate(l, -1.1).pass);
  EXPECT_FALSE(evaluate(l, 1.1).pass);
}

TEST(Limits, EqualsWithTolerance) {
  Limits l;
  l.equals = 4;
  EXPECT_TRUE(evaluate(l, 4).pass);
  EXPECT_FALSE(evaluate(l, 4.5).pass);
  l.tolerance = 0.5;
  l.marginal = 0.1;
  EXPECT_TRUE(evaluate(l, 4.5).pass);
  EXPECT_TRUE(evaluate(l, 4.45).marginal);
  EXPECT_FALSE(evaluate(l, 4.2).marginal);
  EXPECT_FALSE(evaluate(l, 3.4).pass);
}

TEST(Limits, NanAlwaysFails) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(evaluate(max_limit(3), nan).pass);
  EXPECT_FALSE(evaluate(Limits{}, nan).pass);
}

TEST(Limits, EmptyLimitsRecordFiniteValues) {
  EXPECT_TRUE(evaluate(Limits{}, 1e6).pass);
  EXPECT_FALSE(evaluate(Limits{}, std::numeric_limits<double>::infinity()).pass);
}

TEST(Limits, Describe) {
  EXPECT_EQ(log_text(max_limit(3, 1.5)), "<= 3 (marginal band 1.5)");
  Limits r;
  r.min = 0;
  r.max = 2;
  EXPECT_EQ(log_text(r), "[0, 2]");
}

}  // namespace
}  // namespace ypsrig::rig::procedure
