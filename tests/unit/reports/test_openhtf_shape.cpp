// Our JSON record against the structure of OpenHTF's: every field OpenHTF
// writes is there with OpenHTF's type, and the outcomes are OpenHTF's
// values, so tools that read OpenHTF records read ours.
//
// The expected structure is written down here from OpenHTF 1.6.2
// (github.com/google/openhtf, commit efec5c72):
//   openhtf/core/test_record.py   TestRecord.as_base_types, PhaseRecord
//                                 (attr fields + descriptor_id, name,
//                                 codeinfo), CodeInfo, OutcomeDetails,
//                                 Attachment._asdict (mimetype, sha1),
//                                 Outcome, PhaseOutcome
//   openhtf/core/measurements.py  Measurement.as_base_types (name, outcome;
//                                 validators, units, docstring, measured_value
//                                 when set), Outcome
//   openhtf/core/phase_executor.py PhaseExecutionOutcome (phase_result: a
//                                 PhaseResult name, an ExceptionInfo dict or
//                                 None for a timeout)
//   openhtf/util/units.py         UnitDescriptor (name, code, suffix)
//   openhtf/util/logs.py          LogRecord (level, logger_name, source,
//                                 lineno, timestamp_millis, message)
//   openhtf/output/callbacks/json_factory.py  the record as JSON; attachments
//                                 {mimetype, sha1} plus inline "data" (ours: a
//                                 reference under "ypsrig" instead)
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <set>

#include "../../reports/sample_records.hpp"
#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {
namespace {

using nlohmann::json;
using testing::Kind;

enum Type : unsigned { kStr = 1, kInt = 2, kNum = 4, kBool = 8, kNull = 16, kObj = 32, kArr = 64 };

bool is(const json& v, unsigned types) {
  return ((types & kStr) && v.is_string()) || ((types & kInt) && v.is_number_integer()) ||
         ((types & kNum) && v.is_number()) || ((types & kBool) && v.is_boolean()) ||
         ((types & kNull) && v.is_null()) || ((types & kObj) && v.is_object()) ||
         ((types & kArr) && v.is_array());
}

struct Field {
  const char* name;
  unsigned types;
  bool required = true;  // OpenHTF leaves the optional ones out when unset
};

void expect_fields(const json& obj, const std::vector<Field>& fields, const std::string& where) {
  ASSERT_TRUE(obj.is_object()) << where;
  for (const auto& f : fields) {
    if (!obj.contains(f.name)) {
      EXPECT_FALSE(f.required) << where << "." << f.name << " missing";
      continue;
    }
    EXPECT_TRUE(is(obj[f.name], f.types)) << where << "." << f.name << " = " << obj[f.name];
  }
}

// TestRecord.as_base_types.
const std::vector<Field> kTestRecord = {
    {"dut_id", kStr | kNull},    {"station_id", kStr},
    {"start_time_millis", kInt}, {"end_time_millis", kInt | kNull},
    {"outcome", kStr | kNull},   {"outcome_details", kArr},
    {"code_info", kObj},         {"marginal", kBool | kNull},
    {"metadata", kObj},          {"phases", kArr},
    {"subtests", kArr},          {"branches", kArr},
    {"diagnosers", kArr},        {"diagnoses", kArr},
    {"log_records", kArr}};
const std::vector<Field> kCodeInfo = {
    {"name", kStr}, {"docstring", kStr | kNull}, {"sourcecode", kStr}};
const std::vector<Field> kOutcomeDetails = {{"code", kStr | kInt}, {"description", kStr}};
// PhaseRecord: its attr fields, then descriptor_id, name, codeinfo.
const std::vector<Field> kPhase = {{"descriptor_id", kInt},
                                   {"name", kStr},
                                   {"codeinfo", kObj},
                                   {"measurements", kObj | kNull},
                                   {"options", kObj | kNull},
                                   {"diagnosers", kArr},
                                   {"subtest_name", kStr | kNull},
                                   {"start_time_millis", kInt},
                                   {"end_time_millis", kInt | kNull},
                                   {"attachments", kObj},
                                   {"diagnosis_results", kArr},
                                   {"failure_diagnosis_results", kArr},
                                   {"result", kObj | kNull},
                                   {"outcome", kStr | kNull},
                                   {"marginal", kBool | kNull}};
const std::vector<Field> kMeasurement = {
    {"name", kStr},
    {"outcome", kStr},
    {"validators", kArr, false},
    {"units", kObj, false},
    {"docstring", kStr, false},
    {"measured_value", kNum | kStr | kBool | kArr | kNull, false}};
const std::vector<Field> kUnits = {{"name", kStr}, {"code", kStr}, {"suffix", kStr}};
const std::vector<Field> kAttachment = {{"mimetype", kStr}, {"sha1", kStr | kNull}};
const std::vector<Field> kLogRecord = {
    {"level", kInt},  {"logger_name", kStr},      {"source", kStr},
    {"lineno", kInt}, {"timestamp_millis", kInt}, {"message", kStr}};
const std::set<std::string> kTestOutcomes = {"PASS", "FAIL", "ERROR", "TIMEOUT", "ABORTED"};
const std::set<std::string> kPhaseOutcomes = {"PASS", "FAIL", "SKIP", "ERROR"};
const std::set<std::string> kMeasurementOutcomes = {"PASS", "FAIL", "UNSET", "PARTIALLY_SET",
                                                    "SKIPPED"};
const std::set<std::string> kPhaseResults = {"CONTINUE",          "REPEAT",      "SKIP", "STOP",
                                             "FAIL_AND_CONTINUE", "FAIL_SUBTEST"};

void expect_openhtf_shape(const Record& rec, const std::string& what) {
  const json j = json::parse(to_json(rec));
  expect_fields(j, kTestRecord, what);
  expect_fields(j["code_info"], kCodeInfo, what + ".code_info");
  if (!j["outcome"].is_null()) {
    EXPECT_TRUE(kTestOutcomes.contains(j["outcome"])) << j["outcome"];
  }
  for (const auto& d : j["outcome_details"])
    expect_fields(d, kOutcomeDetails, what + ".outcome_details[]");
  for (const auto& l : j["log_records"]) expect_fields(l, kLogRecord, what + ".log_records[]");
  for (std::size_t i = 0; i < j["phases"].size(); ++i) {
    const auto& p = j["phases"][i];
    const std::string at = what + ".phases[" + std::to_string(i) + "]";
    expect_fields(p, kPhase, at);
    expect_fields(p["codeinfo"], kCodeInfo, at + ".codeinfo");
    if (!p["outcome"].is_null()) {
      EXPECT_TRUE(kPhaseOutcomes.contains(p["outcome"])) << at;
    }
    if (p["result"].is_object()) {
      ASSERT_TRUE(p["result"].contains("phase_result")) << at;
      const auto& pr = p["result"]["phase_result"];
      if (pr.is_string()) {
        EXPECT_TRUE(kPhaseResults.contains(pr)) << at << ": " << pr;
      } else if (pr.is_object()) {
        expect_fields(pr, {{"exc_type", kStr}, {"exc_val", kStr}, {"exc_tb", kStr}},
                      at + ".result");
      } else {
        EXPECT_TRUE(pr.is_null()) << at;
      }
    }
    for (const auto& [name, m] : p["measurements"].items()) {
      expect_fields(m, kMeasurement, at + ".measurements." + name);
      EXPECT_EQ(m["name"], name) << "keyed by its name";
      EXPECT_TRUE(kMeasurementOutcomes.contains(m["outcome"])) << name << ": " << m["outcome"];
      if (m.contains("units")) {
        expect_fields(m["units"], kUnits, at + ".measurements." + name + ".units");
      }
      if (m.contains("validators")) {
        for (const auto& v : m["validators"]) EXPECT_TRUE(v.is_string());
      }
    }
    for (const auto& [name, a] : p["attachments"].items())
      expect_fields(a, kAttachment, at + ".attachments." + name);
  }
}

TEST(OpenHtfShape, EveryKindOfRunHasOpenHtfsFieldsAndTypes) {
  for (Kind k : {Kind::kPassing, Kind::kFailing, Kind::kErroring}) {
    Record r = testing::sample_record(k);
    // An attachment of a phase and a step that never ran, to cover both.
    r.attachments.push_back({"calibration.yaml", "runs/calibration.yaml", "application/yaml",
                             std::string(64, 'd'), 10, std::string(40, 'e'), "home", 1});
    r.phases.push_back(testing::never_ran("park"));
    expect_openhtf_shape(r, "record");
  }
}

TEST(OpenHtfShape, TheCheckNoticesAListOfMeasurementsAndAWrongType) {
  // The check above can fail: format 1 wrote measurements as a list, and
  // phase times in nanoseconds under other names.
  json p = json::parse(to_json(testing::sample_record(Kind::kPassing)))["phases"][1];
  json list = p;
  list["measurements"] = json::array();
  EXPECT_NONFATAL_FAILURE(expect_fields(list, kPhase, "p"), "p.measurements");
  p.erase("start_time_millis");
  EXPECT_NONFATAL_FAILURE(expect_fields(p, kPhase, "p"), "p.start_time_millis missing");
}

}  // namespace
}  // namespace ypsrig::reports
