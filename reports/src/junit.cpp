// JUnit XML (Ant/Surefire flavour, Jenkins xunit junit-10.xsd).
#include <map>
#include <sstream>

#include "text_util.hpp"
#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {

namespace {

using detail::seconds;
std::string attr(const std::string& s) {
  return detail::xml_escape(s, true);
}

std::string with_unit(double v, const Unit& u) {
  return format_double(v) + (u.suffix.empty() ? "" : " " + u.suffix);
}

std::string limit_text(const Measurement& m) {
  return m.limits.describe() + (m.units.suffix.empty() ? "" : " " + m.units.suffix);
}

// One <failure>, <error> or <skipped> of a test case.
struct Verdict {
  std::string element, type, message, body;
};

struct Case {
  std::string classname, name;
  std::int64_t ns = 0;  // station time
  std::vector<Verdict> verdicts;
  std::string out;  // <system-out>: every measurement, passing ones too
};

Case phase_case(const std::string& proc, const Phase& p) {
  const std::string group = p.group.empty() ? p.name : p.group;
  Case c{proc + "." + group,
         p.name + (p.attempt > 1 ? "#" + std::to_string(p.attempt) : ""),
         p.duration_ns(),
         {},
         ""};
  std::ostringstream out;
  if (!p.never_ran())
    out << "station time " << seconds(p.duration_ns()) << " s, attempt " << p.attempt << "\n";
  for (const auto& m : p.measurements) {
    out << m.name << " = " << with_unit(m.measured_value, m.units) << ", limit " << limit_text(m)
        << (m.statistic.empty() ? "" : ", statistic " + m.statistic) << ": " << to_string(m.outcome)
        << (m.marginal ? " (marginal)" : "") << "\n";
    if (m.outcome == Outcome::kFail) {
      const std::string msg =
          m.name + " = " + with_unit(m.measured_value, m.units) + ", limit " + limit_text(m);
      c.verdicts.push_back({"failure", "FAIL", msg,
                            msg + (m.statistic.empty() ? "" : " (statistic " + m.statistic + ")")});
    }
  }
  if (!p.message.empty()) out << p.message << "\n";
  c.out = out.str();
  const std::string why = p.message.empty() ? "" : ": " + p.message;
  switch (p.outcome) {
    case Outcome::kError:
    case Outcome::kAborted:
    case Outcome::kTimeout:
      c.verdicts.push_back({"error", to_string(p.outcome), to_string(p.outcome) + why, ""});
      break;
    case Outcome::kFail:
      if (c.verdicts.empty())
        c.verdicts.push_back({"failure", "FAIL", p.message.empty() ? "FAIL" : p.message, ""});
      break;
    case Outcome::kSkip:
      c.verdicts.push_back({"skipped", "SKIP", p.message, ""});
      break;
    default:
      break;
  }
  return c;
}

struct Suite {
  std::string group;
  std::int64_t start_millis = 0;
  std::vector<Case> cases;
};

}  // namespace

std::string to_junit(const Record& r) {
  const std::string proc =
      r.metadata.contains("procedure") ? r.metadata.at("procedure") : std::string("procedure");
  // Suites in order of first appearance of their group. A group step is not
  // a test case: its steps are, and its time is theirs (not counted twice).
  std::vector<Suite> suites;
  std::map<std::string, std::size_t> index;
  std::int64_t station0 = -1, station1 = 0;
  // Conformity of each measurement as suite properties (a testcase has none
  // in the JUnit schema): STEP.MEASUREMENT.KEY.
  std::map<std::string, std::vector<std::pair<std::string, std::string>>> conformity;
  for (const auto& p : r.phases) {
    if (p.kind == "group") continue;
    const std::string group = p.group.empty() ? p.name : p.group;
    const std::string suffix = p.attempt > 1 ? "#" + std::to_string(p.attempt) : "";
    for (const auto& m : p.measurements) {
      auto& props = conformity[group];
      const std::string key = p.name + suffix + "." + m.name + ".";
      props.emplace_back(key + "decision_rule", m.decision.rule);
      if (m.decision.rule == "guarded")
        props.emplace_back(key + "guard_band", format_double(m.decision.guard_band));
      if (m.decision.acceptance_min)
        props.emplace_back(key + "acceptance_min", format_double(*m.decision.acceptance_min));
      if (m.decision.acceptance_max)
        props.emplace_back(key + "acceptance_max", format_double(*m.decision.acceptance_max));
      if (!m.decision.outcome.empty()) props.emplace_back(key + "decision", m.decision.outcome);
      props.emplace_back(key + "pfa", format_double(m.decision.pfa));
      if (m.uncertainty) {
        props.emplace_back(key + "uncertainty_standard", format_double(m.uncertainty->standard));
        props.emplace_back(key + "uncertainty_expanded", format_double(m.uncertainty->expanded));
        props.emplace_back(key + "coverage_factor", format_double(m.uncertainty->coverage_factor));
      }
    }
    if (!index.contains(group)) {
      index[group] = suites.size();
      suites.push_back({group, p.start_time_millis, {}});
    }
    suites[index[group]].cases.push_back(phase_case(proc, p));
    if (!p.never_ran()) {
      if (station0 < 0) station0 = p.start_ns;
      station1 = std::max(station1, p.end_ns);
    }
  }

  const auto count = [](const Suite& s, const char* element) {
    int n = 0;
    for (const auto& c : s.cases)
      for (const auto& v : c.verdicts)
        if (v.element == element) {
          ++n;
          break;
        }
    return n;
  };
  const auto suite_ns = [](const Suite& s) {
    std::int64_t ns = 0;
    for (const auto& c : s.cases) ns += c.ns;
    return ns;
  };
  std::size_t tests = 0;
  int failures = 0, errors = 0;
  std::int64_t total_ns = 0;
  for (const auto& s : suites) {
    tests += s.cases.size();
    failures += count(s, "failure");
    errors += count(s, "error");
    total_ns += suite_ns(s);
  }

  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  o << "<testsuites name=\"" << attr(proc) << "\" tests=\"" << tests << "\" failures=\"" << failures
    << "\" errors=\"" << errors << "\" time=\"" << seconds(total_ns) << "\">\n";
  for (std::size_t id = 0; id < suites.size(); ++id) {
    const auto& s = suites[id];
    o << "  <testsuite name=\"" << attr(proc + "." + s.group) << "\" tests=\"" << s.cases.size()
      << "\" failures=\"" << count(s, "failure") << "\" errors=\"" << count(s, "error")
      << "\" skipped=\"" << count(s, "skipped") << "\" time=\"" << seconds(suite_ns(s))
      << "\" timestamp=\"" << attr(iso_utc(s.start_millis)) << "\" hostname=\""
      << attr(r.station_id) << "\" id=\"" << id << "\" package=\"" << attr(proc) << "\">\n";
    const auto& suite_conformity = conformity[s.group];
    const auto prop = [&](const std::string& k, const std::string& v) {
      o << "      <property name=\"" << attr(k) << "\" value=\"" << attr(v) << "\"/>\n";
    };
    if (id == 0 || !suite_conformity.empty()) o << "    <properties>\n";
    if (id == 0) {
      // The run's identity, once (testsuites has no properties in junit-10.xsd).
      prop("dut_id", r.dut_id);
      prop("station_id", r.station_id);
      prop("outcome", to_string(r.outcome));
      prop("marginal", r.marginal() ? "true" : "false");
      prop("wall_time_s", seconds((r.end_time_millis - r.start_time_millis) * 1000000));
      prop("station_time_s", seconds(station0 < 0 ? 0 : station1 - station0));
      for (const auto& [k, v] : r.metadata) prop(k, v);
    }
    for (const auto& [k, v] : suite_conformity) prop(k, v);
    if (id == 0 || !suite_conformity.empty()) o << "    </properties>\n";
    for (const auto& c : s.cases) {
      o << "    <testcase classname=\"" << attr(c.classname) << "\" name=\"" << attr(c.name)
        << "\" time=\"" << seconds(c.ns) << "\">\n";
      for (const auto& v : c.verdicts)
        o << "      <" << v.element << " type=\"" << v.type << "\" message=\"" << attr(v.message)
          << "\">" << detail::xml_escape(v.body, false) << "</" << v.element << ">\n";
      if (!c.out.empty())
        o << "      <system-out>" << detail::xml_escape(c.out, false) << "</system-out>\n";
      o << "    </testcase>\n";
    }
    o << "  </testsuite>\n";
  }
  o << "</testsuites>\n";
  return o.str();
}

}  // namespace ypsrig::reports
