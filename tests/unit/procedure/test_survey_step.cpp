// The `survey` step: its file form and defaults, its metrics (the catalogue's
// kInSurvey), its errors (file:line:column), a confined output name, and the
// check of its poses against the rig before anything moves.
#include <gtest/gtest.h>

#include <string>

#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/procedure/pose_plan.hpp"

namespace ypsrig::rig::procedure {
namespace {

constexpr const char* kSurveyHead = "procedure: t\nversion: 1\nmain:\n";

std::string survey(const std::string& extra,
                   const std::string& limits = "        survey_rms_px: {max: 0.15}\n") {
  return std::string(kSurveyHead) + "  - survey:\n      name: sv\n" +                        // 4, 5
         "      poses: {grid: {x: [-100, 100], z: [0, 100], yaw_deg: [-90, 90]}}\n" +  // 6
         extra + "      limits:\n" + limits;
}

ParseResult parse_survey(const std::string& text) {
  return parse_procedure(YamlNode::load_string(text, "p.yaml"));
}

TEST(SurveyStep, ParsesWithItsDefaults) {
  const auto r = parse_survey(survey("",
                              "        survey_rms_px: {max: 0.15}\n"
                              "        led_shift_mm: {max: 5}\n"
                              "        leds_resurveyed: {min: 25}\n"));
  ASSERT_TRUE(r.errors.empty()) << r.errors.front().what();
  const Step& s = r.procedure.main.at(0);
  EXPECT_STREQ(s.kind(), "survey");
  EXPECT_EQ(s.name, "sv");
  const auto& v = std::get<SurveyStep>(s.body);
  EXPECT_TRUE(v.solve_mount) << "the mount is solved unless the step says otherwise";
  EXPECT_EQ(v.output, "");
  EXPECT_EQ(expand(v.poses, StageEnvelope::unlimited(), 0).size(), 8u);
  ASSERT_EQ(v.measurements.size(), 3u);
  EXPECT_EQ(v.measurements[0].stat, Statistic::kMax);
  EXPECT_EQ(v.measurements[0].unit, "px");
  EXPECT_EQ(v.measurements[1].stat, Statistic::kMax);
  EXPECT_EQ(v.measurements[1].unit, "mm");
  EXPECT_EQ(v.measurements[2].stat, Statistic::kMin);
  EXPECT_EQ(*v.measurements[2].limits.min, 25);
}

TEST(SurveyStep, TakesOutputAndSolveMount) {
  const auto r = parse_survey(survey("      output: qual/leds.csv\n      solve_mount: false\n"));
  ASSERT_TRUE(r.errors.empty()) << r.errors.front().what();
  const auto& v = std::get<SurveyStep>(r.procedure.main.at(0).body);
  EXPECT_EQ(v.output, "qual/leds.csv") << "kept as written: resolved against --out";
  EXPECT_FALSE(v.solve_mount);
}

TEST(SurveyStep, ErrorsNameTheLineAndColumn) {
  // An output that leaves the run's directory.
  auto r = parse_survey(survey("      output: ../leds.csv\n"));
  ASSERT_FALSE(r.errors.empty());
  EXPECT_EQ(r.errors[0].where().line, 7);
  EXPECT_EQ(r.errors[0].where().column, 15);
  EXPECT_NE(std::string(r.errors[0].what()).find("without '..'"), std::string::npos)
      << r.errors[0].what();
  r = parse_survey(survey("      output: /tmp/leds.csv\n"));
  ASSERT_FALSE(r.errors.empty());
  EXPECT_EQ(r.errors[0].where().line, 7);
  // solve_mount must be a bool.
  r = parse_survey(survey("      solve_mount: maybe\n"));
  ASSERT_FALSE(r.errors.empty());
  EXPECT_EQ(r.errors[0].where().line, 7);
  EXPECT_EQ(r.errors[0].where().column, 20);
  // A measurement a survey step does not produce, and a survey metric elsewhere.
  r = parse_survey(survey("", "        point_error_mm: {max: 1}\n"));
  ASSERT_FALSE(r.errors.empty());
  EXPECT_EQ(r.errors[0].where().line, 8);
  EXPECT_NE(std::string(r.errors[0].what()).find("a 'survey' step produces"), std::string::npos)
      << r.errors[0].what();
  r = parse_survey(std::string(kSurveyHead) +
            "  - measure: {poses: {list: [[0, 0, 60, 0]]}, limits: {led_shift_mm: {max: 1}}}\n");
  ASSERT_FALSE(r.errors.empty());
  EXPECT_NE(std::string(r.errors[0].what()).find("a 'measure' step produces"), std::string::npos)
      << r.errors[0].what();
  // An unknown key in the body, and a missing plan.
  r = parse_survey(survey("      model: physical\n"));
  ASSERT_FALSE(r.errors.empty());
  EXPECT_EQ(r.errors[0].where().line, 7);
  r = parse_survey(std::string(kSurveyHead) + "  - survey: {name: sv}\n");
  ASSERT_FALSE(r.errors.empty());
  EXPECT_EQ(r.errors[0].where().line, 4);
}

TEST(SurveyStep, PosesOutsideTheSoftLimitsAreRefusedBeforeTheRun) {
  const Procedure p = load_procedure_string(survey(""), "p.yaml");
  StageEnvelope env = StageEnvelope::unlimited();
  env.soft_limits[static_cast<std::size_t>(index_of(AxisKind::kX))] = std::pair{-50.0, 50.0};
  const auto errors = check_against_rig(p, env);
  ASSERT_FALSE(errors.empty());
  EXPECT_EQ(errors[0].where().line, 6) << errors[0].what();
}

}  // namespace
}  // namespace ypsrig::rig::procedure
