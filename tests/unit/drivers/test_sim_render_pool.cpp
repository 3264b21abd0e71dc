// The units' lines of a set are rendered on a persistent pool: the lines do
// not depend on how many threads render them (each unit has its own noise
// stream), and the units' noise streams differ. Label `threads` (this
// folder): run under TSan in CI.
#include <gtest/gtest.h>

#include <stdexcept>

#include "sim_test_world.hpp"
#include "ypsrig/drivers/sim/sim_devices.hpp"

namespace ypsrig::drivers::sim {
namespace {

using namespace std::chrono_literals;
using testing::kCentreLed;

constexpr int kSets = 12;  // sets compared (LED on and off, pool reused)

std::vector<RenderedLines> render_sets(std::size_t threads) {
  auto cfg = testing::test_world_config();
  cfg.render_threads = threads;
  SimClock clock(0.0);
  SimWorld world(cfg, clock);
  std::vector<RenderedLines> sets;
  for (int k = 0; k < kSets; ++k) {
    world.all_leds_off();
    if (k % 3 != 0)
      world.set_led((kCentreLed + static_cast<std::size_t>(k)) % world.led_count(), true);
    sets.push_back(world.render_lines(2ms));
    clock.advance(10ms);
  }
  return sets;
}

TEST(SimRenderPool, LinesDoNotDependOnTheNumberOfThreads) {
  const auto one = render_sets(1);
  for (std::size_t threads : {2u, 3u}) {
    const auto many = render_sets(threads);
    ASSERT_EQ(many.size(), one.size());
    for (std::size_t k = 0; k < one.size(); ++k) {
      EXPECT_EQ(many[k].lines, one[k].lines) << "set " << k << ", " << threads << " threads";
      EXPECT_EQ(many[k].saturated, one[k].saturated);
    }
  }
}

TEST(SimRenderPool, EveryUnitHasItsOwnNoise) {
  // The leading dummy elements carry read noise only (no light, no fixed
  // pattern): equal streams would give equal values there.
  const auto sets = render_sets(0);
  const auto& lines = sets.front().lines;
  ASSERT_EQ(lines.size(), 3u);
  const auto dummies = [&](std::size_t u) {
    return std::vector<std::uint16_t>(lines[u].begin(), lines[u].begin() + 16);
  };
  EXPECT_NE(dummies(0), dummies(1));
  EXPECT_NE(dummies(1), dummies(2));
  EXPECT_NE(std::vector<std::uint16_t>(sets[3].lines[0].begin(), sets[3].lines[0].begin() + 16),
            dummies(0))
      << "a new stream per set";
}

// start_render takes the scene; the world then answers other calls (the
// stage, the LEDs) while the lines render, and what changes after the start
// is not in them: the lines equal those of a render_lines at the same time.
TEST(SimRenderPool, ARenderInFlightDrawsTheSceneOfItsStart) {
  auto cfg = testing::test_world_config();
  cfg.render_threads = 2;
  SimClock a_clock(0.0), b_clock(0.0);
  SimWorld a(cfg, a_clock), b(cfg, b_clock);
  for (SimWorld* w : {&a, &b}) w->set_led(kCentreLed, true);
  const RenderedLines whole = a.render_lines(2ms);
  b.start_render(2ms, b_clock.now());
  b.all_leds_off();  // after the exposure ended: not in this set
  for (int k = 0; k < 20; ++k) (void)b.stage_status();
  b.set_ambient(1e6);
  const RenderedLines split = b.collect_render();
  EXPECT_EQ(split.lines, whole.lines);
  EXPECT_EQ(split.saturated, whole.saturated);
  // The next set sees the change.
  EXPECT_NE(b.render_lines(2ms).lines, whole.lines);
}

// A board destroyed with a capture begun collects its render: the world
// renders one set at a time, and would otherwise wait for it for ever.
TEST(SimRenderPool, ABoardLeftWithACaptureBegunFreesTheWorld) {
  SimClock clock(0.0);
  SimWorld world(testing::test_world_config(), clock);
  {
    SimCcdArray ccd(world);
    ASSERT_TRUE(ccd.configure());
    ASSERT_TRUE(ccd.activate());
    ASSERT_TRUE(ccd.begin_capture(1s));
  }
  EXPECT_EQ(world.render_lines(2ms).lines.size(), world.config().sensor_as_built.size());
}

TEST(SimRenderPool, CollectingWithoutARenderIsAProgrammingError) {
  SimClock clock(0.0);
  SimWorld world(testing::test_world_config(), clock);
  EXPECT_THROW((void)world.collect_render(), std::logic_error);
}

}  // namespace
}  // namespace ypsrig::drivers::sim
