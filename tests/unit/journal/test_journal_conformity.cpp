// Conformity fields in the journal (schema version 4): a measurement's
// uncertainty, budget and decision, a pose's expanded uncertainties — and
// NULL / defaults for measurements without them.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "ypsrig/rig/journal/journal.hpp"

namespace ypsrig::rig::journal {
namespace {

namespace fs = std::filesystem;

TEST(JournalConformity, UncertaintyBudgetAndDecisionRoundTrip) {
  const fs::path db =
      fs::temp_directory_path() / ("ypsrig-journal-conformity-" + std::to_string(::getpid()));
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(db.string() + ext);
  {
    auto j = Journal::open(db.string());
    ASSERT_TRUE(j);
    const RunId run = *j->begin_run({});
    MeasurementRecord m;
    m.step = "accuracy";
    m.name = "position_error_mm";
    m.value = 2.9;
    m.unit = "mm";
    m.limits.max = 3.0;
    m.statistic = "max";
    m.outcome = Outcome::kFail;
    m.uncertainty = Uncertainty{0.15, 0.3, 2, {{"image_noise", 0.12}, {"stage", 0.09}}};
    m.decision.rule = "guarded";
    m.decision.guard_band = 1;
    m.decision.acceptance_max = 2.7;
    m.decision.pfa = 0.25;
    m.decision.outcome = "inconclusive";
    ASSERT_TRUE(j->add_measurement(run, m));
    MeasurementRecord count;
    count.step = "accuracy";
    count.name = "leds_seen";
    count.value = 9;
    count.limits.min = 3;
    ASSERT_TRUE(j->add_measurement(run, count));
    PoseRecord p;
    p.step = "accuracy";
    p.status = "ok";
    p.position_uncertainty_mm = 0.12;
    p.attitude_uncertainty_rad = 2e-4;
    ASSERT_TRUE(j->commit_pose(run, p));

    const auto ms = *j->measurements(run);
    ASSERT_EQ(ms.size(), 2u);
    ASSERT_TRUE(ms[0].uncertainty);
    EXPECT_EQ(ms[0].uncertainty->expanded, 0.3);
    ASSERT_EQ(ms[0].uncertainty->budget.size(), 2u);
    EXPECT_EQ(ms[0].uncertainty->budget[1].source, "stage");
    EXPECT_EQ(ms[0].uncertainty->budget[1].standard, 0.09);
    EXPECT_EQ(ms[0].decision.rule, "guarded");
    EXPECT_EQ(ms[0].decision.acceptance_max, 2.7);
    EXPECT_FALSE(ms[0].decision.acceptance_min);
    EXPECT_EQ(ms[0].decision.pfa, 0.25);
    EXPECT_EQ(ms[0].decision.outcome, "inconclusive");
    EXPECT_FALSE(ms[1].uncertainty) << "a count has none";
    EXPECT_EQ(ms[1].decision.rule, "simple");
    const auto ps = *j->poses(run, "accuracy", 1);
    ASSERT_EQ(ps.size(), 1u);
    EXPECT_EQ(ps[0].position_uncertainty_mm, 0.12);
    EXPECT_EQ(ps[0].attitude_uncertainty_rad, 2e-4);
  }
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(db.string() + ext);
}

}  // namespace
}  // namespace ypsrig::rig::journal
