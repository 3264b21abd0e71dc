// The home step on the simulated rig: a home that is not needed (every axis
// already referenced, no alarm) is a move to the home position; an
// unreferenced stage, or `reference: always`, runs the homing routine.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "../drivers/sim_test_world.hpp"
#include "sim_rig.hpp"
#include "ypsrig/drivers/sim/sim_devices.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/procedure/loader.hpp"

namespace ypsrig::rig::engine {
namespace {

namespace fs = std::filesystem;

// One home per section, and a measure pose between them that leaves the
// stage away from home.
std::string home_procedure_text(const std::string& park) {
  return "procedure: homes\nversion: 1\n"
         "setup:\n  - {name: home, home: all}\n"
         "main:\n"
         "  - measure:\n"
         "      name: away\n"
         "      poses: {list: [[40, -30, 90, 20]]}\n"
         "      limits: {leds_seen: {min: 3}}\n"
         "teardown:\n  - {name: park, home: " +
         park + "}\n";
}

class HomeStep : public ::testing::Test {
 protected:
  void SetUp() override {
    db_ = fs::temp_directory_path() /
          ("ypsrig-home-" + std::to_string(::getpid()) + "-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".db");
    fs::remove(db_);
  }
  void TearDown() override {
    for (const char* ext : {"", "-wal", "-shm"}) fs::remove(db_.string() + ext);
  }

  struct RunResult {
    RunReport report;
    std::vector<ActivityKind> activities;  // in order, repeats collapsed
    std::vector<std::string> logs;
    std::int64_t park_ns = 0;  // the park step's station time
    drivers::StageStatus end;
  };
  RunResult run(const std::string& park) {
    const auto cfg = drivers::sim::testing::test_world_config();
    testing::SimRig rig(cfg);
    HardwareExecutor exec({rig.stage, rig.leds, rig.ccd, rig.clock}, testing::true_model(cfg));
    EXPECT_TRUE(exec.bring_up());
    const auto proc = procedure::load_procedure_string(home_procedure_text(park), "homes.yaml");
    auto j = journal::Journal::open(db_.string());
    EXPECT_TRUE(j);
    const auto id = *j->begin_run({});
    RunControl control;
    RunResult o;
    SequencerOptions opt;
    opt.on_activity = [&o](const Activity& a) {
      if (o.activities.empty() || o.activities.back() != a.kind) o.activities.push_back(a.kind);
    };
    Sequencer seq(proc, exec, rig.clock, control, &*j, id);
    o.report = seq.run(opt);
    const auto logs = j->logs(id);
    const auto steps = j->steps(id);
    EXPECT_TRUE(logs && steps);
    if (logs)
      for (const auto& l : *logs) o.logs.push_back(l.message);
    if (steps)
      for (const auto& st : *steps)
        if (st.step == "park") o.park_ns = st.finished_ns - st.started_ns;
    o.end = *rig.stage.poll();
    return o;
  }
  static long count(const std::vector<ActivityKind>& v, ActivityKind k) {
    return std::count(v.begin(), v.end(), k);
  }
  static long skipped(const std::vector<std::string>& logs) {
    return std::count_if(logs.begin(), logs.end(), [](const std::string& m) {
      return m.find("homing skipped") != std::string::npos;
    });
  }
  fs::path db_;
};

// How close a settled move ends to its target (mm, or rad for yaw): the
// sim's in-position windows (0.002 mm, 5e-5 rad) with room for its
// repeatability draw.
constexpr double kSettledNearHome = 0.01;

TEST_F(HomeStep, AReferencedStageMovesHomeWithoutHomingAgain) {
  const auto o = run("all");
  ASSERT_EQ(o.report.outcome, Outcome::kPass) << o.report.message;
  // The power-on stage is not referenced: setup homes. The park finds every
  // axis referenced: a move, and the record says so.
  EXPECT_EQ(count(o.activities, ActivityKind::kHoming), 1);
  EXPECT_EQ(o.activities.front(), ActivityKind::kHoming);
  EXPECT_EQ(o.activities.back(), ActivityKind::kMoving);
  EXPECT_EQ(skipped(o.logs), 1);
  const auto home = drivers::sim::testing::test_world_config().stage.home;
  for (const auto& a : o.end.axes) EXPECT_NEAR(a.position, home[a.axis], kSettledNearHome);
  EXPECT_TRUE(o.end.homed());
  EXPECT_TRUE(o.end.settled());
}

TEST_F(HomeStep, ReferenceAlwaysRunsTheHomingRoutine) {
  const auto o = run("{axes: all, reference: always}");
  ASSERT_EQ(o.report.outcome, Outcome::kPass) << o.report.message;
  EXPECT_EQ(count(o.activities, ActivityKind::kHoming), 2);
  EXPECT_EQ(o.activities.back(), ActivityKind::kHoming);
  EXPECT_EQ(skipped(o.logs), 0);
}

TEST_F(HomeStep, TheSkippedHomeTakesLessStationTimeThanTheRoutine) {
  // The homing routine searches at the axes' homing velocity; the move runs
  // at their full profile: the point of skipping.
  const auto skip = run("all");
  const auto always = run("{axes: all, reference: always}");
  ASSERT_EQ(skip.report.outcome, Outcome::kPass);
  ASSERT_EQ(always.report.outcome, Outcome::kPass);
  ASSERT_GT(skip.park_ns, 0);
  EXPECT_LT(skip.park_ns, always.park_ns);
}

TEST(HomeStepSyntax, TheMappingFormIsStrict) {
  const auto ok = procedure::load_procedure_string(
      "procedure: p\nversion: 1\nmain:\n  - {name: h, home: {axes: [x, yaw], reference: always}}\n",
      "p.yaml");
  const auto& h = std::get<procedure::HomeStep>(ok.main.at(0).body);
  EXPECT_EQ(h.reference, procedure::HomeStep::Reference::kAlways);
  EXPECT_EQ(h.axes.size(), 2u);
  const auto def = procedure::load_procedure_string(
      "procedure: p\nversion: 1\nmain:\n  - {name: h, home: all}\n", "p.yaml");
  EXPECT_EQ(std::get<procedure::HomeStep>(def.main.at(0).body).reference,
            procedure::HomeStep::Reference::kIfNeeded);
  const auto error_of = [](const std::string& home) {
    try {
      procedure::load_procedure_string(
          "procedure: p\nversion: 1\nmain:\n  - {name: h, home: " + home + "}\n", "p.yaml");
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string bad = error_of("{axes: all, reference: sometimes}");
  EXPECT_NE(bad.find("p.yaml:4"), std::string::npos) << bad;
  EXPECT_NE(bad.find("'if-needed' or 'always'"), std::string::npos) << bad;
  EXPECT_NE(bad.find("sometimes"), std::string::npos) << bad;
  const std::string unknown = error_of("{axes: all, rehome: true}");
  EXPECT_NE(unknown.find("rehome"), std::string::npos) << unknown;
  const std::string missing = error_of("{reference: always}");
  EXPECT_NE(missing.find("axes"), std::string::npos) << missing;
}

}  // namespace
}  // namespace ypsrig::rig::engine
