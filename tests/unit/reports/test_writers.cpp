// JUnit XML (validated by xmllint against the Jenkins xunit schema), CSV and
// HTML content, and goldens with volatile fields stripped.
#include <gtest/gtest.h>
#include <unistd.h>
#include <regex>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>

#include "../../reports/sample_records.hpp"
#include "report_test_util.hpp"
#include "support/paths.hpp"
#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {
namespace {

namespace fs = std::filesystem;
using testing::Kind;
using testing::sample_record;
using ypsrig::test::kSourceDir;

class Writers : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ypsrig-reports-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // xmllint's verdict on `xml` against the shipped schema.
  testing::CommandResult validate(const std::string& xml, const std::string& name) {
    const fs::path f = dir_ / name;
    testing::write_file(f, xml);
    return testing::run_command("xmllint --noout --schema " + kSourceDir +
                                "/tests/data/junit-10.xsd " + f.string());
  }
  fs::path dir_;
};

bool have_xmllint() {
  return testing::run_command("xmllint --version").code == 0;
}

TEST_F(Writers, JunitOfPassingFailingAndErroringRunsValidates) {
  if (!have_xmllint()) GTEST_SKIP() << "xmllint not installed (libxml2-utils)";
  for (auto [k, name] :
       {std::pair{Kind::kPassing, "pass.xml"}, std::pair{Kind::kFailing, "fail.xml"},
        std::pair{Kind::kErroring, "error.xml"}}) {
    const auto r = validate(to_junit(sample_record(k)), name);
    EXPECT_EQ(r.code, 0) << name << ": " << r.output;
  }
}

TEST_F(Writers, SchemaCheckRejectsInvalidJunit) {
  // The validation above can fail: a testsuite without its required counts.
  if (!have_xmllint()) GTEST_SKIP() << "xmllint not installed (libxml2-utils)";
  std::string xml = to_junit(sample_record(Kind::kPassing));
  const auto at = xml.find(" failures=\"", xml.find("<testsuite "));
  xml.erase(at, xml.find('"', at + 11) + 1 - at);
  EXPECT_NE(validate(xml, "bad.xml").code, 0);
}

TEST_F(Writers, JunitFailureCarriesValueLimitAndUnit) {
  const Record rec = sample_record(Kind::kFailing);
  const std::string xml = to_junit(rec);
  const auto& m = rec.phases[1].measurements[0];
  ASSERT_EQ(m.outcome, Outcome::kFail);
  const std::string msg =
      "point_error_max_mm = " + format_double(m.measured_value) + " mm, limit [0, 3] mm";
  EXPECT_NE(xml.find("<failure type=\"FAIL\" message=\"" + msg + "\""), std::string::npos) << xml;
  // A suite per group, a test case per step execution (the retry gets #2).
  EXPECT_NE(xml.find("<testsuite name=\"yps-acceptance.setup\""), std::string::npos);
  EXPECT_NE(xml.find("<testsuite name=\"yps-acceptance.main\""), std::string::npos);
  EXPECT_NE(xml.find("classname=\"yps-acceptance.main\" name=\"accuracy#2\""), std::string::npos);
  // Identity once, escaped.
  EXPECT_NE(xml.find("<property name=\"operator\" value=\"A. Tester &lt;qa&amp;co&gt;\"/>"),
            std::string::npos);
}

TEST_F(Writers, JunitErrorForAnErroredPhase) {
  const std::string xml = to_junit(sample_record(Kind::kErroring));
  EXPECT_NE(xml.find("<error type=\"ERROR\" message=\"ERROR: stage: following error on axis z "
                     "(&quot;x&quot; &gt; 0.5 mm)\""),
            std::string::npos)
      << xml;
  EXPECT_NE(xml.find("errors=\"1\""), std::string::npos);
}

// What a CI server reads, by an independent parser (python3's xml.etree):
// counts and times that add up, passing values visible, properties once,
// hostname and timestamps, a step that never ran as skipped.
TEST_F(Writers, JunitAsAnIndependentReaderSeesIt) {
  if (testing::run_command("python3 --version").code != 0) GTEST_SKIP() << "no python3";
  Record rec = sample_record(Kind::kPassing);
  // A group step around accuracy: its time must not count twice.
  Phase group;
  group.name = "accuracy-group";
  group.kind = "group";
  group.group = "main";
  group.outcome = Outcome::kPass;
  group.start_ns = rec.phases[1].start_ns;
  group.end_ns = rec.phases[1].end_ns;
  rec.phases.insert(rec.phases.begin() + 1, group);
  rec.phases.push_back(testing::never_ran("park"));
  const fs::path f = dir_ / "run.xml";
  testing::write_file(f, to_junit(rec));
  const auto r = testing::run_command("python3 " + kSourceDir +
                                      "/tests/unit/reports/junit_summary.py " + f.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["properties"], 6 + rec.metadata.size()) << "the run's properties, once";
  EXPECT_GT(j["conformity_properties"], 0) << "every measurement's decision rule, as properties";
  ASSERT_EQ(j["suites"].size(), 3u) << "setup, main, teardown";
  const auto& main = j["suites"][1];
  EXPECT_EQ(main["hostname"], "bench-1");
  EXPECT_EQ(main["timestamp"], ypsrig::iso_utc(rec.phases[2].start_time_millis));
  ASSERT_EQ(main["cases"].size(), 1u) << "the group step is not a test case";
  const auto& acc = main["cases"][0];
  EXPECT_EQ(acc["name"], "accuracy");
  const double step_s = static_cast<double>(rec.phases[2].duration_ns()) * 1e-9;
  constexpr double kSurefireTimeS = 0.001;  // Surefire times have millisecond resolution
  EXPECT_NEAR(acc["time"].get<double>(), step_s, kSurefireTimeS) << "the step's own time";
  EXPECT_NE(
      acc["system_out"].get<std::string>().find(
          "point_error_max_mm = " + format_double(rec.phases[2].measurements[0].measured_value)),
      std::string::npos)
      << "a passing value is visible: " << acc["system_out"];
  EXPECT_TRUE(acc["verdicts"].empty());
  const auto& park = j["suites"][2]["cases"][0];
  EXPECT_EQ(park["name"], "park");
  EXPECT_EQ(park["verdicts"][0], "skipped");
  EXPECT_EQ(park["time"], 0.0);
}

TEST_F(Writers, JunitReaderNoticesTimesThatDoNotAddUp) {
  // The reader above can fail: a suite whose time is not its cases'.
  if (testing::run_command("python3 --version").code != 0) GTEST_SKIP() << "no python3";
  std::string xml = to_junit(sample_record(Kind::kFailing));
  const auto at = xml.find("time=\"", xml.find("<testsuite name=\"yps-acceptance.main\""));
  xml.replace(at, xml.find('"', at + 6) + 1 - at, "time=\"999.000\"");
  const fs::path f = dir_ / "bad.xml";
  testing::write_file(f, xml);
  const auto r = testing::run_command("python3 " + kSourceDir +
                                      "/tests/unit/reports/junit_summary.py " + f.string());
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("add up"), std::string::npos) << r.output;
}

TEST_F(Writers, CsvHasEveryMeasurementAndObservation) {
  const Record rec = sample_record(Kind::kFailing);
  const std::string csv = to_csv(rec);
  std::size_t measurements = 0, observations = 0, rows = 0;
  for (const auto& p : rec.phases) {
    measurements += p.measurements.size();
    for (const auto& s : p.poses) observations += s.observations.size();
  }
  std::istringstream in(csv);
  std::size_t seen_m = 0, seen_o = 0;
  for (std::string line; std::getline(in, line); ++rows) {
    if (rows == 0) continue;
    // Every row has the header's 29 fields (no field here is quoted).
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), 28) << line;
    seen_m += line.starts_with("measurement,");
    seen_o += line.starts_with("observation,");
  }
  EXPECT_EQ(seen_m, measurements);
  EXPECT_EQ(seen_o, observations);
}

// OWASP CSV injection: a text cell that a spreadsheet would run as a formula
// is prefixed with a single quote; numbers keep their sign (issue 13 item 17).
TEST_F(Writers, CsvTextCellsCannotBeFormulas) {
  EXPECT_EQ(csv_text_cell("=HYPERLINK(\"http://x\")"), "\"'=HYPERLINK(\"\"http://x\"\")\"");
  EXPECT_EQ(csv_text_cell("+1+2"), "'+1+2");
  EXPECT_EQ(csv_text_cell("-2+3"), "'-2+3");
  EXPECT_EQ(csv_text_cell("@SUM(A1)"), "'@SUM(A1)");
  EXPECT_EQ(csv_text_cell("\tcmd"), "'\tcmd");
  EXPECT_EQ(csv_text_cell("-1.5"), "-1.5");
  EXPECT_EQ(csv_text_cell("YPS-000002"), "YPS-000002");
  EXPECT_EQ(csv_text_cell("a,b"), "\"a,b\"");

  Record rec = sample_record(Kind::kFailing);
  rec.dut_id = "=HYPERLINK(\"http://evil\",\"x\")";
  const std::string csv = to_csv(rec);
  EXPECT_EQ(csv.find(",=HYPERLINK"), std::string::npos) << csv.substr(0, 400);
  EXPECT_EQ(csv.find(",\"=HYPERLINK"), std::string::npos) << csv.substr(0, 400);
  EXPECT_NE(csv.find(",\"'=HYPERLINK"), std::string::npos) << csv.substr(0, 400);
}

TEST_F(Writers, HtmlIsSelfContainedWithVerdictFirstAndPlots) {
  const std::string html = to_html(sample_record(Kind::kFailing));
  // No script, no external resource.
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("http://"), html.find("http://www.w3.org/2000/svg"));
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find(" src="), std::string::npos);
  // Verdict before the measurements, six plots, A4 print rules.
  EXPECT_LT(html.find("class=\"verdict fail\""), html.find("<h2>Measurements"));
  std::size_t svgs = 0;
  for (auto at = html.find("<svg"); at != std::string::npos; at = html.find("<svg", at + 1)) ++svgs;
  EXPECT_EQ(svgs, 6u);
  EXPECT_NE(html.find("@page{size:A4;margin:0}"), std::string::npos)
      << "no page margin: no room for the browser's header and footer";
  EXPECT_NE(html.find("@media print"), std::string::npos);
  EXPECT_NE(html.find("Sensor model coefficients"), std::string::npos);
  // The calibration in use beside the identity; the log; depth by distance.
  EXPECT_LT(html.find("<h2>Calibration in use"), html.find("<h2>Measurements"));
  EXPECT_NE(html.find(std::string(64, 'c')), std::string::npos) << "its SHA-256";
  EXPECT_NE(html.find("retrying accuracy in 1 s"), std::string::npos) << "the log records";
  EXPECT_NE(html.find("distance to the LEDs seen"), std::string::npos);
}

std::size_t occurrences(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST_F(Writers, HtmlExplainsItsPlotsAndListsEveryFailingStep) {
  const Record rec = sample_record(Kind::kFailing);
  const std::string html = to_html(rec);
  // Legends: mean/max bars, LEDs vs poses; the limit line labelled.
  EXPECT_NE(html.find(">mean |error|</text>"), std::string::npos);
  EXPECT_NE(html.find(">max |error|</text>"), std::string::npos);
  EXPECT_NE(html.find(">LED</text>"), std::string::npos);
  EXPECT_NE(html.find(">pose, solved</text>"), std::string::npos);
  EXPECT_NE(html.find(">limit 3 mm</text>"), std::string::npos);
  // The arrows' exaggeration and what the histogram counts.
  EXPECT_NE(html.find("XY error vectors, drawn "), std::string::npos);
  EXPECT_NE(html.find(">error \u00d7 "), std::string::npos);
  EXPECT_NE(html.find("Histogram of the 3D position error"), std::string::npos);
  // Marginal bands with the limits: [0, 3] with a 0.3 band.
  EXPECT_NE(html.find("[0, 3]; marginal below 0.3 or above 2.7"), std::string::npos);
  // Both failing attempts in the outcome details, with what failed.
  EXPECT_NE(html.find("step accuracy, attempt 1: point_error_max_mm = "), std::string::npos);
  EXPECT_NE(html.find("step accuracy, attempt 2: point_error_max_mm = "), std::string::npos);
  // The calibration once (its block), not again in the identity table.
  EXPECT_EQ(occurrences(html, "runs/calibration.yaml"), 1u);
  // Both clocks, labelled.
  EXPECT_NE(html.find("Duration, wall time"), std::string::npos);
  EXPECT_NE(html.find("Steps, station time"), std::string::npos);
  EXPECT_NE(html.find("<th>Station time (s)</th>"), std::string::npos);
}

// A track phase's flashes become two plots: the errors over time (against
// its RMS limit) and the true and tracked paths; a record without flashes
// has neither (the six plots above).
TEST_F(Writers, HtmlPlotsATrackPhasesFlashes) {
  Record rec = sample_record(Kind::kPassing);
  Phase tr;
  tr.name = "lissajous";
  tr.kind = "track";
  tr.outcome = Outcome::kPass;
  Measurement m;
  m.name = "dynamic_position_error_mm";
  m.limits.max = 1.5;
  m.measured_value = 0.9;
  m.outcome = Outcome::kPass;
  tr.measurements.push_back(m);
  for (int i = 0; i < 200; ++i) {
    const double t = 0.02 * i;
    tr.track.push_back({t, 100 * std::sin(t) + 0.5, 80 * std::sin(1.5 * t), 100 * std::sin(t),
                        80 * std::sin(1.5 * t), 0.5 + 0.1 * std::cos(7 * t), 0.03, 9.9});
  }
  const std::size_t before = occurrences(to_html(rec), "<svg");
  rec.phases.push_back(tr);
  const std::string html = to_html(rec);
  EXPECT_EQ(occurrences(html, "<svg"), before + 2);
  EXPECT_NE(html.find(">lissajous: error over time</text>"), std::string::npos);
  EXPECT_NE(html.find(">lissajous: path (world x-y)</text>"), std::string::npos);
  EXPECT_NE(html.find(">RMS limit 1.5 mm</text>"), std::string::npos);
  EXPECT_NE(html.find(">tracked</text>"), std::string::npos);
}

TEST_F(Writers, EveryFormatRendersTheSameBytesTwice) {
  const Record r = sample_record(Kind::kFailing);
  EXPECT_EQ(to_junit(r), to_junit(sample_record(Kind::kFailing)));
  EXPECT_EQ(to_html(r), to_html(sample_record(Kind::kFailing)));
  EXPECT_EQ(to_csv(r), to_csv(sample_record(Kind::kFailing)));
}

// Goldens: the failing run in every format, volatile fields stripped.
TEST_F(Writers, GoldenFilesMatch) {
  Record r = sample_record(Kind::kFailing);
  // Three poses per phase keep the goldens reviewable; the writers loop the same over all.
  for (auto& p : r.phases)
    if (p.poses.size() > 3) p.poses.resize(3);
  const bool update = std::getenv("YPSRIG_UPDATE_GOLDEN") != nullptr;
  for (auto [name, text] :
       {std::pair{"failing.json", to_json(r)}, std::pair{"failing.junit.xml", to_junit(r)},
        std::pair{"failing.csv", to_csv(r)},
        std::pair{"erroring.junit.xml", to_junit(sample_record(Kind::kErroring))}}) {
    const fs::path golden = fs::path(kSourceDir) / "tests/data/golden" / name;
    const std::string got = testing::strip_volatile(text);
    if (update) testing::write_file(golden, got);
    ASSERT_TRUE(fs::exists(golden)) << golden << " (YPSRIG_UPDATE_GOLDEN=1 writes it)";
    EXPECT_EQ(got, testing::slurp(golden)) << name;
  }
}

TEST_F(Writers, StrippingRemovesTimesOnly) {
  // A golden must notice a changed value but not a changed time.
  Record a = sample_record(Kind::kFailing), b = a;
  b.start_time_millis += 5000;
  b.phases[1].end_ns += 7;
  EXPECT_EQ(testing::strip_volatile(to_json(a)), testing::strip_volatile(to_json(b)));
  EXPECT_EQ(testing::strip_volatile(to_junit(a)), testing::strip_volatile(to_junit(b)));
  b.phases[1].measurements[0].measured_value += 0.25;
  EXPECT_NE(testing::strip_volatile(to_json(a)), testing::strip_volatile(to_json(b)));
}

}  // namespace
}  // namespace ypsrig::reports

namespace ypsrig::reports {
namespace {

bool have_poppler() {
  return ::access("/usr/bin/pdftotext", X_OK) == 0 && ::access("/usr/bin/pdfinfo", X_OK) == 0;
}

Record record_with_conformity() {
  Record r = testing::sample_record(Kind::kPassing);
  for (auto& p : r.phases)
    for (auto& m : p.measurements) {
      if (m.units.suffix != "mm" || !m.limits.max) continue;
      m.uncertainty = Uncertainty{0.0625, 0.125, 2, {{"image_noise", 0.05}, {"stage", 0.0375}}};
      m.decision = {"guarded", 1, std::nullopt, *m.limits.max - 0.125, 1e-6, "accept"};
    }
  return r;
}

TEST_F(Writers, CertificateIsOnePageWithRuleMeasurandsTraceabilityAndApproval) {
  if (!have_poppler()) GTEST_SKIP() << "pdftotext/pdfinfo (poppler-utils) missing";
  const Record r = record_with_conformity();
  const std::string pdf = to_certificate_pdf(r);
  EXPECT_EQ(pdf, to_certificate_pdf(r)) << "same record, same bytes";
  const fs::path f = dir_ / "certificate.pdf";
  testing::write_file(f, pdf);
  const auto info = testing::run_command("pdfinfo " + f.string());
  ASSERT_EQ(info.code, 0) << info.output;
  // pdfinfo pads its keys to the longest one present ("Custom Metadata:").
  EXPECT_TRUE(std::regex_search(info.output, std::regex("Pages:\\s+1\\n"))) << info.output;
  EXPECT_NE(info.output.find("595.276 x 841.89"), std::string::npos) << "A4: " << info.output;
  const auto text = testing::run_command("pdftotext -layout " + f.string() + " -");
  ASSERT_EQ(text.code, 0) << text.output;
  for (const char* want :
       {"Certificate of conformity", "YPS-0001", "Verdict: PASS", "Decision rule",
        "guarded (ISO 14253-1)", "U (k=2)", "0.125", "guarded w=1", "Traceability",
        "aaaaaaaaaaaaaaaa", "ypsrig 0.1.0", "calibration: runs/calibration.yaml", "Approved by"})
    EXPECT_NE(text.output.find(want), std::string::npos) << "missing '" << want << "' in\n"
                                                         << text.output;
}

}  // namespace
}  // namespace ypsrig::reports
