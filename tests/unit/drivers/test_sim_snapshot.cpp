// The sim world's snapshot format (sim_snapshot.cpp: one serialize() for
// both directions). The SHA-256 of a known state's bytes is pinned: a change
// to the format must be deliberate (bump SimWorld::kStateVersion, then this).
#include <gtest/gtest.h>

#include <string_view>

#include "sim_test_world.hpp"
#include "ypsrig/foundation/digest.hpp"

namespace ypsrig::drivers::sim {
namespace {

using namespace std::chrono_literals;

// A state that touches every part of the format: a move under way with a
// stall armed, an alarm latched, LED faults, stray light, a mirror, a lens
// ghost, frame drops and a timeout.
void make_known_state(SimWorld& w, SimClock& clock) {
  w.stage_enable(true);
  ASSERT_TRUE(w.stage_home());
  clock.advance(20s);
  ASSERT_TRUE(w.stage_move(StagePose{50, -20, 60, 0.25, 0, 0}));
  clock.advance(120ms);
  w.inject_alarm(AxisKind::kY, 0x42);
  w.inject_stall(AxisKind::kZ);
  w.set_led_fault(2, {LedFaultKind::kWeak, 0.3, 0.5});
  w.set_led(6, true);
  w.drop_frames(2);
  w.set_ambient(4321);
  w.add_stray_light({1, 900, 200, 3e4});
  w.add_reflection({4, solver::Vec3(0, 0, 2100), solver::Vec3::UnitZ(), 0.25});
  w.set_lens_reflection(solver::Reflection{0.1, 40, 2});
  w.set_led_timeout(true);
  (void)w.render_lines(5000us);  // advances the noise counter
}

// Pinned from the format as it was before serialize() replaced the mirrored
// save_state/restore_state (the bytes are the same).
constexpr std::size_t kPinnedSize = 1051;
constexpr const char* kPinnedSha256 =
    "36ce654349dc87793c563a6907fa054b593f1f4dd1ae8e942e05934e531ae07e";

std::string digest(const std::vector<std::uint8_t>& bytes) {
  return sha256_hex(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

TEST(SimSnapshot, TheFormatOfAKnownStateIsPinned) {
  SimClock clock(0.0);
  SimWorld w(testing::test_world_config(), clock);
  ASSERT_NO_FATAL_FAILURE(make_known_state(w, clock));
  const auto bytes = w.save_state();
  EXPECT_EQ(SimWorld::kStateVersion, 1u);
  EXPECT_EQ(bytes.size(), kPinnedSize);
  EXPECT_EQ(digest(bytes), kPinnedSha256)
      << "the snapshot format changed: bump kStateVersion and update the pin";
}

TEST(SimSnapshot, SaveRestoreSaveRoundTrips) {
  SimClock clock(0.0);
  SimWorld a(testing::test_world_config(), clock);
  ASSERT_NO_FATAL_FAILURE(make_known_state(a, clock));
  const auto saved = a.save_state();
  SimClock later(0.0);
  later.advance(clock.now());  // the same reading: restored bit for bit
  SimWorld b(testing::test_world_config(), later);
  ASSERT_TRUE(b.restore_state(saved));
  EXPECT_EQ(b.save_state(), saved);
  // On a clock that shows another time the times move, nothing else.
  SimClock other(0.0);
  other.advance(clock.now() + 3s);
  SimWorld c(testing::test_world_config(), other);
  ASSERT_TRUE(c.restore_state(saved));
  EXPECT_EQ(c.save_state().size(), saved.size());
}

}  // namespace
}  // namespace ypsrig::drivers::sim
