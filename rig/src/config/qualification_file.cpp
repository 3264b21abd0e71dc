#include "ypsrig/rig/config/qualification_file.hpp"

#include <cmath>
#include <set>
#include <sstream>

#include "yaml_text.hpp"
#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/config/file_kind.hpp"

namespace ypsrig::rig {

using yaml_text::num;
using yaml_text::quoted;

namespace {

constexpr const char* kQualificationFormat = "ypsrig-qualification-1";

void source_text(std::ostringstream& o, const char* key, const QualificationFile::Source& s) {
  o << key << ":\n";
  if (!s.name.empty()) o << "  name: " << quoted(s.name) << "\n";
  if (!s.version.empty()) o << "  version: " << quoted(s.version) << "\n";
  o << "  file: " << quoted(s.file) << "\n  sha256: " << quoted(s.sha256) << "\n";
}

QualificationFile::Source parse_source(const YamlNode& n) {
  n.expect_keys({"name", "version", "file", "sha256"});
  return {n.get_string("name", ""), n.get_string("version", ""), n.get_string("file", ""),
          n.get_string("sha256", "")};
}

// An ISO 8601 UTC time that reads back to itself (no normalised Feb 30).
std::string parse_time(const YamlNode& root, const char* key) {
  const YamlNode n = root.at(key);
  const std::string s = n.as_string("an ISO 8601 UTC time");
  const auto ms = parse_iso_utc(s);
  if (!ms) n.fail("an ISO 8601 UTC time, e.g. 2026-12-17T08:00:00.000Z");
  if (iso_utc(*ms).substr(0, 19) != s.substr(0, 19))
    n.fail("a real date and time (it normalises to " + iso_utc(*ms) + ")");
  return s;
}

double sigma_at(const YamlNode& n, const std::string& key, const std::string& what) {
  const double v = n.get_double(key, what);
  if (!(v >= 0) || !std::isfinite(v)) n.at(key).fail(what);
  return v;
}

}  // namespace

std::string qualification_file_text(const QualificationFile& q) {
  std::ostringstream o;
  o << "# ypsrig rig qualification (schema: fixtures/README.md, \"Qualification files\")\n";
  o << "format: " << kQualificationFormat << "\n";
  o << "qualified_utc: " << quoted(q.qualified_utc) << "\n";
  o << "valid_until_utc: " << quoted(q.valid_until_utc) << "\n";
  source_text(o, "rig", q.rig);
  source_text(o, "procedure", q.procedure);
  source_text(o, "calibration", q.calibration);
  o << "run: {uuid: " << quoted(q.run_uuid) << ", id: " << q.run_id
    << ", journal: " << quoted(q.journal) << "}\n";
  o << "software_version: " << quoted(q.software_version) << "\n";
  if (q.stage_position_mm || q.stage_attitude_deg) {
    o << "stage_repeatability:";
    if (q.stage_position_mm) o << "\n  position_mm: " << num(*q.stage_position_mm);
    if (q.stage_attitude_deg) o << "\n  attitude_deg: " << num(*q.stage_attitude_deg);
    o << "\n";
  }
  o << "leds:\n";
  for (const auto& l : q.leds)
    o << "  - {name: " << quoted(l.name) << ", xyz: [" << num(l.position_world_mm.x()) << ", "
      << num(l.position_world_mm.y()) << ", " << num(l.position_world_mm.z())
      << "], u_mm: " << num(l.u_mm) << "}\n";
  o << "results:" << (q.results.empty() ? " []\n" : "\n");
  for (const auto& r : q.results)
    o << "  - {step: " << quoted(r.step) << ", name: " << quoted(r.name)
      << ", value: " << num(r.value) << ", unit: " << quoted(r.unit) << "}\n";
  return o.str();
}

QualificationFile parse_qualification_file(const YamlNode& r) {
  expect_file_kind(r, FileKind::kQualification);
  r.expect_keys({"format", "qualified_utc", "valid_until_utc", "rig", "procedure", "calibration",
                 "run", "software_version", "stage_repeatability", "leds", "results"});
  if (r.get_string("format") != kQualificationFormat)
    r.at("format").fail(std::string("'") + kQualificationFormat + "'");
  QualificationFile q;
  q.qualified_utc = parse_time(r, "qualified_utc");
  q.valid_until_utc = parse_time(r, "valid_until_utc");
  if (*parse_iso_utc(q.valid_until_utc) < *parse_iso_utc(q.qualified_utc))
    r.at("valid_until_utc").fail("a time after qualified_utc (" + q.qualified_utc + ")");
  q.rig = parse_source(r.at("rig"));
  if (q.rig.name.empty()) r.at("rig").fail("the rig's name (name:)");
  if (auto p = r.find("procedure")) q.procedure = parse_source(*p);
  if (auto c = r.find("calibration")) q.calibration = parse_source(*c);
  if (auto run = r.find("run")) {
    run->expect_keys({"uuid", "id", "journal"});
    q.run_uuid = run->get_string("uuid", "");
    q.run_id = run->get_int("id", 0);
    q.journal = run->get_string("journal", "");
  }
  q.software_version = r.get_string("software_version", "");
  if (auto s = r.find("stage_repeatability")) {
    s->expect_keys({"position_mm", "attitude_deg"});
    if (s->has("position_mm"))
      q.stage_position_mm = sigma_at(*s, "position_mm", "a standard uncertainty in mm >= 0");
    if (s->has("attitude_deg"))
      q.stage_attitude_deg =
          sigma_at(*s, "attitude_deg", "a standard uncertainty in degrees >= 0");
  }
  const YamlNode leds = r.at("leds");
  std::set<std::string> names;
  for (const auto& l : leds.items()) {
    l.expect_keys({"name", "xyz", "u_mm"});
    QualificationFile::Led led;
    led.name = l.get_string("name");
    if (!names.insert(led.name).second) l.at("name").fail("a name no other LED has");
    const auto xyz = l.at("xyz").as_doubles(3, "[X, Y, Z] in world mm");
    led.position_world_mm = {xyz[0], xyz[1], xyz[2]};
    led.u_mm = sigma_at(l, "u_mm", "a standard uncertainty in mm >= 0");
    q.leds.push_back(std::move(led));
  }
  if (q.leds.size() < 3) leds.fail("a list of at least 3 LEDs");
  if (auto res = r.find("results"))
    for (const auto& item : res->items()) {
      item.expect_keys({"step", "name", "value", "unit"});
      q.results.push_back({item.get_string("step"), item.get_string("name"),
                           item.get_string("unit", ""), item.get_double("value")});
    }
  return q;
}

QualificationFile load_qualification_file(const std::string& path) {
  return parse_qualification_file(YamlNode::load_file(path));
}

std::string qualification_mismatch(const QualificationFile& q, const std::string& rig_name,
                                   const std::vector<std::string>& led_names) {
  if (q.rig.name != rig_name)
    return "it qualifies rig '" + q.rig.name + "', not '" + rig_name + "'";
  if (q.leds.size() != led_names.size())
    return "it has " + std::to_string(q.leds.size()) + " LEDs, the rig " +
           std::to_string(led_names.size());
  for (std::size_t j = 0; j < led_names.size(); ++j)
    if (q.leds[j].name != led_names[j])
      return "its LED " + std::to_string(j + 1) + " is '" + q.leds[j].name + "', the rig's '" +
             led_names[j] + "'";
  return "";
}

bool expired(const QualificationFile& q, std::int64_t now_millis) {
  const auto until = parse_iso_utc(q.valid_until_utc);
  return !until || now_millis > *until;
}

}  // namespace ypsrig::rig
