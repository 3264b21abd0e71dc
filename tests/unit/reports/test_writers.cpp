// JUnit XML (validated by xmllint against the Jenkins xunit schema), CSV and
// HTML content, and goldens with volatile fields stripped.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>

#include "../../reports/sample_records.hpp"
#include "report_test_util.hpp"
#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {
namespace {

namespace fs = std::filesystem;
using testing::Kind;
using testing::sample_record;
const std::string kSrc = YPSRIG_SOURCE_DIR;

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
    return testing::run_command("xmllint --noout --schema " + kSrc + "/tests/data/junit-10.xsd " +
                                f.string());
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
  // A suite per group, a unique classname + name per case (the retry gets #2).
  EXPECT_NE(xml.find("<testsuite name=\"yps-acceptance.setup\""), std::string::npos);
  EXPECT_NE(xml.find("<testsuite name=\"yps-acceptance.main\""), std::string::npos);
  EXPECT_NE(xml.find("classname=\"yps-acceptance.main.accuracy\" name=\"point_error_max_mm#2\""),
            std::string::npos);
  // Identity at suite level, escaped.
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
  EXPECT_NE(html.find("@page{size:A4"), std::string::npos);
  EXPECT_NE(html.find("@media print"), std::string::npos);
  EXPECT_NE(html.find("Sensor model coefficients"), std::string::npos);
  // The calibration in use beside the identity; the log; depth by distance.
  EXPECT_LT(html.find("<h2>Calibration in use"), html.find("<h2>Measurements"));
  EXPECT_NE(html.find(std::string(64, 'c')), std::string::npos) << "its SHA-256";
  EXPECT_NE(html.find("retrying accuracy in 1 s"), std::string::npos) << "the log records";
  EXPECT_NE(html.find("distance to the LEDs seen"), std::string::npos);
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
    const fs::path golden = fs::path(kSrc) / "tests/data/golden" / name;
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
  EXPECT_NE(info.output.find("Pages:          1"), std::string::npos) << info.output;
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
