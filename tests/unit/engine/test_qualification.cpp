// Rig qualification through `ypsrig run` on the simulated rig: a passed
// procedures/rig-qualification.yaml writes the qualification file, and later
// runs measure with it (its LEDs, its stage term), refuse an expired one or
// warn as the procedure says, refuse one of another LED bank; the stage
// repeatability metric recovers a stage made deliberately unrepeatable.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "support/paths.hpp"
#include "support/run_command.hpp"
#include "ypsrig/foundation/digest.hpp"
#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/config/qualification_file.hpp"

namespace {

namespace fs = std::filesystem;
using ypsrig::test::kSourceDir;
using ypsrig::testing::run_ypsrig;
using ypsrig::testing::slurp;

const std::string kQualSimRig = kSourceDir + "/fixtures/rigs/sim.yaml";

fs::path qual_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("ypsrig-qual-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// fixtures/rigs/sim.yaml with its relative paths made absolute, to be
// written elsewhere.
std::string sim_rig_text() {
  std::string rig = slurp(kQualSimRig);
  rig.replace(rig.find("sim-ceiling-leds.csv"), 20,
              kSourceDir + "/fixtures/rigs/sim-ceiling-leds.csv");
  rig.replace(rig.find("../sensors/yps-paper.yaml"), 25,
              kSourceDir + "/fixtures/sensors/yps-paper.yaml");
  return rig;
}

nlohmann::json qual_record(const fs::path& out, int run) {
  return nlohmann::json::parse(slurp(out / ("run-" + std::to_string(run) + ".json")));
}

bool qual_logged(const nlohmann::json& rec, const std::string& text) {
  return rec.dump().find(text) != std::string::npos;
}

// A qualification of the sim rig by text: its LED survey as it is, `until`
// its end of validity.
void write_qualification(const fs::path& file, const std::string& until,
                         const std::string& first_led = "L01") {
  const auto csv = ypsrig::rig::read_led_csv(kSourceDir + "/fixtures/rigs/sim-ceiling-leds.csv");
  std::ofstream o(file);
  o << "format: ypsrig-qualification-1\nqualified_utc: \"2026-01-01T00:00:00.000Z\"\n"
    << "valid_until_utc: \"" << until << "\"\nrig: {name: sim-paper-prototype}\n"
    << "stage_repeatability: {position_mm: 0.05, attitude_deg: 0.002}\nleds:\n";
  for (std::size_t r = 0; r < csv.rows(); ++r)
    o << "  - {name: " << (r == 0 ? first_led : csv.text(r, "led")) << ", xyz: ["
      << csv.text(r, "X") << ", " << csv.text(r, "Y") << ", " << csv.text(r, "Z")
      << "], u_mm: 0.05}\n";
}

// Two poses, no accuracy limit that could fail on the nominal sensor.
void write_short_procedure(const fs::path& file, const std::string& qualification) {
  std::ofstream(file) << "procedure: short\nversion: 1\n"
                      << qualification
                      << "main:\n  - home: all\n"
                         "  - measure: {name: m, poses: {list: [[0, 0, 60, 0], [50, 0, 60, 30]]},"
                         " limits: {leds_seen: {min: 3}}}\n";
}

TEST(RigQualification, APassedRunWritesItAndAcceptanceMeasuresWithIt) {
  const fs::path dir = qual_dir("chain");
  const auto cal =
      run_ypsrig("run " + kSourceDir + "/procedures/calibration.yaml --rig " + kQualSimRig +
                 " --serial YPS-000001 --batch --out " + (dir / "cal").string());
  ASSERT_EQ(cal.code, 0) << cal.output;
  const std::string cal_file = (dir / "cal" / "calibration.yaml").string();
  const auto q =
      run_ypsrig("run " + kSourceDir + "/procedures/rig-qualification.yaml --rig " + kQualSimRig +
                 " --calibration " + cal_file + " --batch --out " + (dir / "q").string());
  ASSERT_EQ(q.code, 0) << q.output;
  const fs::path qfile = dir / "q" / "qualification.yaml";
  ASSERT_TRUE(fs::exists(qfile));
  const auto qf = ypsrig::rig::load_qualification_file(qfile.string());
  EXPECT_EQ(qf.rig.name, "sim-paper-prototype");
  EXPECT_EQ(qf.procedure.name, "rig-qualification");
  EXPECT_EQ(qf.calibration.sha256, *ypsrig::sha256_file(cal_file));
  ASSERT_EQ(qf.leds.size(), 25u);
  constexpr std::int64_t k90DaysMs = 90LL * 86'400'000;
  EXPECT_EQ(*ypsrig::parse_iso_utc(qf.valid_until_utc) - *ypsrig::parse_iso_utc(qf.qualified_utc),
            k90DaysMs);
  // The sim stage's repeatability is 0.002 mm: below what the golden sensor
  // resolves, so the bound is the sensor's (~0.05 mm), under the 0.1 limit.
  ASSERT_TRUE(qf.stage_position_mm && qf.stage_attitude_deg);
  EXPECT_GT(*qf.stage_position_mm, 0.0);
  EXPECT_LT(*qf.stage_position_mm, 0.1);
  bool survey_result = false;
  for (const auto& r : qf.results) survey_result = survey_result || r.name == "survey_rms_px";
  EXPECT_TRUE(survey_result);
  const auto qrec = qual_record(dir / "q", 1);
  EXPECT_TRUE(qual_logged(qrec, "qualification-written"));
  bool survey_xy = false;  // the survey's X and Y, what the later steps measured with
  for (const auto& p : qrec["ypsrig"]["placements"])
    survey_xy = survey_xy || p["source"] == "survey";
  EXPECT_TRUE(survey_xy) << qrec["ypsrig"]["placements"].dump();

  // Acceptance with it: the qualification's LEDs, its stage term, recorded.
  const auto a =
      run_ypsrig("run " + kSourceDir + "/procedures/acceptance.yaml --rig " + kQualSimRig +
                 " --calibration " + cal_file + " --qualification " + qfile.string() +
                 " --serial YPS-000001 --batch --out " + (dir / "a").string());
  ASSERT_EQ(a.code, 0) << a.output;
  const auto rec = qual_record(dir / "a", 1);
  EXPECT_EQ(rec["metadata"]["qualification_status"], "valid");
  EXPECT_EQ(rec["metadata"]["qualification_sha256"], *ypsrig::sha256_file(qfile.string()));
  EXPECT_EQ(rec["metadata"]["qualification_valid_until"], qf.valid_until_utc);
  EXPECT_TRUE(qual_logged(rec, "stage repeatability (qualification)"));
  EXPECT_TRUE(qual_logged(rec, "measuring with rig qualification"));
  const auto& leds = rec["ypsrig"]["leds_world_mm"];
  ASSERT_EQ(leds.size(), 25u);
  for (std::size_t j = 0; j < 25; ++j)
    EXPECT_DOUBLE_EQ(leds[j][0].get<double>(), qf.leds[j].position_world_mm.x()) << j;

  // The certificate states it; without one, acceptance warns and says so.
  const fs::path pdf = dir / "a" / "cert.pdf";
  const auto c = run_ypsrig("report 1 --db " + (dir / "a" / "journal.db").string() +
                            " --format certificate -o " + pdf.string());
  ASSERT_EQ(c.code, 0) << c.output;
  const auto text = ypsrig::testing::run_shell("pdftotext -layout " + pdf.string() + " -");
  EXPECT_NE(text.output.find("qualification of " + qf.qualified_utc), std::string::npos)
      << text.output;
  const auto none = run_ypsrig("run " + kSourceDir + "/procedures/acceptance.yaml --rig " +
                               kQualSimRig + " --calibration " + cal_file +
                               " --serial YPS-000001 --batch --out " + (dir / "n").string());
  ASSERT_EQ(none.code, 0) << none.output;
  const auto nrec = qual_record(dir / "n", 1);
  EXPECT_EQ(nrec["metadata"]["qualification_status"], "none");
  EXPECT_TRUE(qual_logged(nrec, "the rig has no qualification"));
  fs::remove_all(dir);
}

TEST(RigQualification, AnExpiredOneIsRefusedOrWarnedAsTheProcedureSays) {
  const fs::path dir = qual_dir("expired");
  write_qualification(dir / "old.yaml", "2026-02-01T00:00:00.000Z");
  write_short_procedure(dir / "refuse.yaml", "");
  const auto r = run_ypsrig("run " + (dir / "refuse.yaml").string() + " --rig " + kQualSimRig +
                            " --qualification " + (dir / "old.yaml").string() + " --batch --out " +
                            (dir / "r").string());
  EXPECT_EQ(r.code, 2) << r.output;  // bad input: nothing recorded
  EXPECT_NE(r.output.find("valid_until_utc"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("re-qualify the rig"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "r" / "journal.db"));

  write_short_procedure(dir / "warn.yaml", "qualification: {expired: warn}\n");
  const auto w = run_ypsrig("run " + (dir / "warn.yaml").string() + " --rig " + kQualSimRig +
                            " --qualification " + (dir / "old.yaml").string() + " --batch --out " +
                            (dir / "w").string());
  ASSERT_EQ(w.code, 0) << w.output;
  const auto rec = qual_record(dir / "w", 1);
  EXPECT_EQ(rec["metadata"]["qualification_status"], "expired");
  EXPECT_TRUE(qual_logged(rec, "expired on 2026-02-01T00:00:00.000Z"));

  // A valid one of another LED bank is refused, whatever the procedure says.
  write_qualification(dir / "other.yaml", "2099-01-01T00:00:00.000Z", "X01");
  const auto o = run_ypsrig("run " + (dir / "warn.yaml").string() + " --rig " + kQualSimRig +
                            " --qualification " + (dir / "other.yaml").string() +
                            " --batch --out " + (dir / "o").string());
  EXPECT_EQ(o.code, 2) << o.output;
  EXPECT_NE(o.output.find("its LED 1 is 'X01', the rig's 'L01'"), std::string::npos) << o.output;

  // The same in a rig file: `ypsrig validate` names it; it says an old one expired.
  std::string rig = sim_rig_text();
  rig.replace(rig.find("\nsensor: ") + 1, 0, "qualification: other.yaml\n");
  std::ofstream(dir / "rig.yaml") << rig;
  const auto v = run_ypsrig("validate " + (dir / "rig.yaml").string());
  EXPECT_EQ(v.code, 2) << v.output;
  EXPECT_NE(v.output.find("rig.yaml:"), std::string::npos) << v.output;
  EXPECT_NE(v.output.find("a qualification of this rig and its LED bank"), std::string::npos)
      << v.output;
  const auto vo = run_ypsrig("validate " + (dir / "old.yaml").string());
  EXPECT_EQ(vo.code, 0) << vo.output;
  EXPECT_NE(vo.output.find("valid until 2026-02-01T00:00:00.000Z: EXPIRED"), std::string::npos)
      << vo.output;

  // A procedure that refuses a rig without one.
  write_short_procedure(dir / "must.yaml", "qualification: {missing: refuse}\n");
  const auto m = run_ypsrig("run " + (dir / "must.yaml").string() + " --rig " + kQualSimRig +
                            " --batch --out " + (dir / "m").string());
  EXPECT_EQ(m.code, 2) << m.output;
  EXPECT_NE(m.output.find("refuses a rig without one"), std::string::npos) << m.output;
  fs::remove_all(dir);
}

// A stage 100 x less repeatable than the sim rig's (0.2 mm per linear axis):
// the bound recovers it. 4 poses x 5 passes give 48 degrees of freedom, the
// scatter's sd is ~10 %, and the image noise (~0.1 mm per axis) is removed in
// quadrature: the bound lies within 0.8-2 x the true sigma.
constexpr double kUnrepeatableMm = 0.2;

TEST(RigQualification, TheStageRepeatabilityBoundRecoversAnUnrepeatableStage) {
  const fs::path dir = qual_dir("stage");
  std::string rig = sim_rig_text();
  for (const char* from : {"repeatability_sigma: 0.002}", "repeatability_sigma: 0.002}",
                           "repeatability_sigma: 0.0015}"}) {
    const auto at = rig.find(from);
    ASSERT_NE(at, std::string::npos);
    rig.replace(at, std::string(from).size(), "repeatability_sigma: 0.2}");
  }
  std::ofstream(dir / "rig.yaml") << rig;
  std::ofstream(dir / "rep.yaml")
      << "procedure: rep\nversion: 1\nmain:\n  - home: all\n"
         "  - measure:\n      name: rep\n      repeat: 5\n"
         "      poses: {list: [[-150, -150, 30, -90], [150, -150, 120, 0], [150, 150, 30, 90],"
         " [-150, 150, 120, 180]]}\n"
         "      limits: {stage_repeatability_mm: {max: 10}, stage_repeatability_deg: {max: 10}}\n";
  // A calibrated sensor: the nominal one's model error would swamp the
  // image noise that the residuals measure.
  const auto cal =
      run_ypsrig("run " + kSourceDir + "/procedures/calibration.yaml --rig " + kQualSimRig +
                 " --serial YPS-000001 --batch --out " + (dir / "cal").string());
  ASSERT_EQ(cal.code, 0) << cal.output;
  const auto r =
      run_ypsrig("run " + (dir / "rep.yaml").string() + " --rig " + (dir / "rig.yaml").string() +
                 " --calibration " + (dir / "cal" / "calibration.yaml").string() +
                 " --batch --out " + (dir / "o").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto rec = qual_record(dir / "o", 1);
  double bound = -1;
  for (const auto& ph : rec["phases"])
    if (ph["name"] == "rep") bound = ph["measurements"]["stage_repeatability_mm"]["measured_value"];
  std::printf("stage repeatability bound %.4f mm for a %.3f mm stage\n", bound, kUnrepeatableMm);
  EXPECT_GT(bound, 0.8 * kUnrepeatableMm);
  EXPECT_LT(bound, 2.0 * kUnrepeatableMm);
  fs::remove_all(dir);
}

}  // namespace
