#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "ypsrig/solver/motion_time.hpp"
#include "ypsrig/solver/tour.hpp"

namespace ypsrig::solver {
namespace {

// Closed forms against each other: agreement to rounding.
constexpr double kRoundingS = 1e-12;
// Costs of two orders compared: a tour's cost is a sum of a few dozen terms.
constexpr double kSumRoundingS = 1e-9;

// The sim rig's stage (fixtures/rigs/sim.yaml): x, y, z in mm, yaw in rad.
StageMotion sim_stage() {
  const double deg = M_PI / 180.0;
  StageMotion s;
  s.axes = {{100, 500, 0.020, 0.02, 50, 0.040, 0.002},
            {100, 500, 0.020, 0.025, 50, 0.050, 0.002},
            {30, 200, 0.030, 0.01, 50, 0.030, 0.002},
            {60 * deg, 300 * deg, 0.030, 0.01 * deg, 45 * deg, 0.040, 0.003 * deg}};
  return s;
}

// The farthest a rest-to-rest move gets in time t under the limits (the
// inverse of the minimum time): a*t^2/4 while the peak stays below v, else
// v*(t - v/a).
double reach(double t, double v, double a) {
  return t <= 2 * v / a ? a * t * t / 4 : v * (t - v / a);
}

TEST(MotionTime, TrapezoidMatchesClosedFormAndIntegration) {
  // Triangle (short) and trapezoid (long) moves, and the boundary between.
  const double v = 30, a = 200;  // the sim's z axis: boundary at v²/a = 4.5 mm
  EXPECT_NEAR(trapezoid_time_s(0, v, a), 0, kRoundingS);
  EXPECT_NEAR(trapezoid_time_s(2.0, v, a), 2 * std::sqrt(2.0 / a), kRoundingS);
  EXPECT_NEAR(trapezoid_time_s(4.5, v, a), 2 * v / a, kRoundingS);  // both forms agree here
  EXPECT_NEAR(trapezoid_time_s(4.5, v, a), 4.5 / v + v / a, kRoundingS);
  EXPECT_NEAR(trapezoid_time_s(-60.0, v, a), 60.0 / v + v / a, kRoundingS);
  // The minimum time is exactly the time in which the move reaches d.
  constexpr double kRoundingMm = 1e-9;
  for (double d : {0.3, 1.0, 4.5, 17.0, 180.0})
    EXPECT_NEAR(reach(trapezoid_time_s(d, v, a), v, a), d, kRoundingMm) << d;
}

TEST(MotionTime, SlowestAxisRulesAndSettleIsAdded) {
  const StageMotion s = sim_stage();
  const std::vector<double> from{0, 0, 0, 0}, to{100, 0, 60, 0};
  // z: 60 mm at 30 mm/s dominates; full ringing amplitude (60 >= 50 mm).
  const auto& z = s.axes[2];
  const double z_time =
      60.0 / 30 + 30.0 / 200 + z.ringing_decay_s * std::log(0.01 / 0.002) + z.settle_s;
  EXPECT_NEAR(s.move_time_s(from, to), z_time, kRoundingS);
  // An axis that does not move only settles.
  EXPECT_NEAR(axis_move_time_s(z, 0), z.settle_s, kRoundingS);
  // Ringing scales with the travel: below window -> no decay time.
  EXPECT_NEAR(axis_move_time_s(z, 5), trapezoid_time_s(5, 30, 200) + z.settle_s, kRoundingS);
  EXPECT_NEAR(s.move_time_s(to, from), s.move_time_s(from, to), kRoundingS);
}

// Random poses in the sim rig's acceptance volume.
TourProblem random_problem(std::mt19937_64& rng, std::size_t n) {
  std::uniform_real_distribution<double> xy(-200, 200), z(0, 180), yaw(-3, 3);
  std::vector<double> start{xy(rng), xy(rng), z(rng), yaw(rng)};
  std::vector<std::vector<double>> poses;
  for (std::size_t i = 0; i < n; ++i) poses.push_back({xy(rng), xy(rng), z(rng), yaw(rng)});
  return {n, sim_stage().travel_matrix(start, poses)};
}

std::vector<std::size_t> drawn(std::size_t n) {
  std::vector<std::size_t> o(n);
  std::iota(o.begin(), o.end(), std::size_t{0});
  return o;
}

bool is_permutation_of_n(std::vector<std::size_t> o, std::size_t n) {
  std::sort(o.begin(), o.end());
  return o == drawn(n);
}

TEST(Tour, ExactEqualsBruteForceOnSmallInstances) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const auto p = random_problem(rng, 6);
    auto o = drawn(6);
    double brute = path_cost(p, o);
    while (std::next_permutation(o.begin(), o.end())) brute = std::min(brute, path_cost(p, o));
    EXPECT_NEAR(path_cost(p, exact_order(p)), brute, kSumRoundingS);
    EXPECT_NEAR(tour_lower_bound(p), brute, kSumRoundingS);
  }
}

TEST(Tour, HeuristicNeverWorseThanDrawnAndLocallyOptimal) {
  std::mt19937_64 rng(12);
  for (std::size_t n : {14u, 20u, 40u, 80u}) {
    for (int trial = 0; trial < 3; ++trial) {
      const auto p = random_problem(rng, n);
      auto o = order_tour(p);
      ASSERT_TRUE(is_permutation_of_n(o, n));
      const double c = path_cost(p, o);
      EXPECT_LE(c, path_cost(p, drawn(n)) + kSumRoundingS);
      EXPECT_LE(c, path_cost(p, nearest_neighbour_order(p)) + kSumRoundingS);
      // 2-opt- and Or-opt-optimal: neither finds an improving move any more.
      EXPECT_FALSE(improve_two_opt(p, o)) << n;
      EXPECT_FALSE(improve_or_opt(p, o)) << n;
      // The lower bound is below what was achieved (MST bound beyond kExactTourMax).
      const double lb = tour_lower_bound(p);
      EXPECT_GT(lb, 0);
      EXPECT_LE(lb, c + kSumRoundingS);
    }
  }
}

TEST(Tour, LowerBoundBelowEveryOrderOnRandomInstances) {
  std::mt19937_64 rng(13);
  for (std::size_t n : {1u, 3u, 9u, 13u, 25u}) {
    const auto p = random_problem(rng, n);
    const double lb = tour_lower_bound(p);
    auto o = drawn(n);
    for (int k = 0; k < 50; ++k) {
      std::shuffle(o.begin(), o.end(), rng);
      EXPECT_LE(lb, path_cost(p, o) + kSumRoundingS) << n;
    }
  }
}

TEST(Tour, TwoOptRemovesACrossing) {
  // Four poses on a line visited out of order: 2-opt straightens the path.
  StageMotion line;
  line.axes = {{100, 500, 0, 0, 0, 0, 0}};
  std::vector<std::vector<double>> poses{{10}, {30}, {20}, {40}};
  const TourProblem p{4, line.travel_matrix(std::vector<double>{0}, poses)};
  std::vector<std::size_t> o{0, 1, 2, 3};  // 0 -> 10 -> 30 -> 20 -> 40
  EXPECT_TRUE(improve_two_opt(p, o));
  EXPECT_EQ(o, (std::vector<std::size_t>{0, 2, 1, 3}));
}

}  // namespace
}  // namespace ypsrig::solver
