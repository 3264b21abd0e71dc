// JUnit XML (Ant/Surefire flavour, Jenkins xunit junit-10.xsd).
#include <map>
#include <sstream>

#include "text_util.hpp"
#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {

namespace {

using detail::seconds;
std::string attr(const std::string& s) {
  return detail::xml_escape(s, true);
}

struct Case {
  std::string classname, name;
  std::int64_t ns = 0;
  std::string kind;  // "", "failure", "error", "skipped"
  std::string message, body;
};

std::string with_unit(double v, const Unit& u) {
  return format_double(v) + (u.suffix.empty() ? "" : " " + u.suffix);
}

}  // namespace

std::string to_junit(const Record& r) {
  const std::string proc =
      r.metadata.contains("procedure") ? r.metadata.at("procedure") : std::string("procedure");
  // Suites in order of first appearance of their group.
  std::vector<std::string> order;
  std::map<std::string, std::vector<Case>> suites;
  // Conformity of each measurement as suite properties (a testcase has none
  // in the JUnit schema): PHASE.MEASUREMENT.KEY.
  std::map<std::string, std::vector<std::pair<std::string, std::string>>> conformity;
  for (const auto& p : r.phases) {
    const std::string group = p.group.empty() ? p.name : p.group;
    if (!suites.contains(group)) order.push_back(group);
    auto& cases = suites[group];
    const std::string cls = proc + "." + group + "." + p.name;
    const std::string suffix = p.attempt > 1 ? "#" + std::to_string(p.attempt) : "";
    const std::int64_t dur = p.end_ns - p.start_ns;
    bool failed_measurement = false;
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
      Case c{cls, m.name + suffix, 0, "", "", ""};
      if (m.outcome == Outcome::kFail) {
        failed_measurement = true;
        c.kind = "failure";
        c.message = m.name + " = " + with_unit(m.measured_value, m.units) + ", limit " +
                    m.limits.describe() + (m.units.suffix.empty() ? "" : " " + m.units.suffix);
        if (m.decision.outcome == "inconclusive")
          c.message += " (inconclusive, " + m.decision.rule + " rule, U = " +
                       (m.uncertainty ? with_unit(m.uncertainty->expanded, m.units) : "0") + ")";
        c.body = c.message + (m.statistic.empty() ? "" : " (statistic " + m.statistic + ")");
      } else if (m.outcome == Outcome::kError || m.outcome == Outcome::kAborted) {
        c.kind = "error";
        c.message = m.name + ": " + to_string(m.outcome);
      } else if (m.outcome == Outcome::kSkip || m.outcome == Outcome::kUnset) {
        c.kind = "skipped";
        c.message = m.name + ": not measured";
      }
      cases.push_back(c);
    }
    const bool errored = p.outcome == Outcome::kError || p.outcome == Outcome::kAborted;
    if (p.measurements.empty() || (errored && !failed_measurement)) {
      // The phase itself is a test case: it carries the time and the error.
      Case c{cls, p.name + suffix, dur, "", "", ""};
      if (errored) {
        c.kind = "error";
        c.message = std::string(to_string(p.outcome)) + (p.message.empty() ? "" : ": " + p.message);
      } else if (p.outcome == Outcome::kFail) {
        c.kind = "failure";
        c.message = p.message.empty() ? "FAIL" : p.message;
      } else if (p.outcome == Outcome::kSkip) {
        c.kind = "skipped";
        c.message = p.message;
      }
      cases.push_back(c);
    } else if (!cases.empty()) {
      cases[cases.size() - p.measurements.size()].ns = dur;  // phase time on its first case
    }
  }

  std::ostringstream o;
  int tests = 0, failures = 0, errors = 0;
  std::int64_t total_ns = 0;
  for (const auto& [g, cases] : suites)
    for (const auto& c : cases) {
      ++tests;
      failures += c.kind == "failure";
      errors += c.kind == "error";
      total_ns += c.ns;
    }
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  o << "<testsuites name=\"" << attr(proc) << "\" tests=\"" << tests << "\" failures=\"" << failures
    << "\" errors=\"" << errors << "\" time=\"" << seconds(total_ns) << "\">\n";
  int id = 0;
  for (const auto& g : order) {
    const auto& cases = suites[g];
    int f = 0, e = 0, s = 0;
    std::int64_t ns = 0;
    for (const auto& c : cases) {
      f += c.kind == "failure";
      e += c.kind == "error";
      s += c.kind == "skipped";
      ns += c.ns;
    }
    o << "  <testsuite name=\"" << attr(proc + "." + g) << "\" tests=\"" << cases.size()
      << "\" failures=\"" << f << "\" errors=\"" << e << "\" skipped=\"" << s << "\" time=\""
      << seconds(ns) << "\" timestamp=\"" << attr(iso_utc(r.start_time_millis)) << "\" id=\""
      << id++ << "\" package=\"" << attr(proc) << "\">\n";
    o << "    <properties>\n";
    const auto prop = [&](const std::string& k, const std::string& v) {
      o << "      <property name=\"" << attr(k) << "\" value=\"" << attr(v) << "\"/>\n";
    };
    prop("dut_id", r.dut_id);
    prop("station_id", r.station_id);
    prop("outcome", to_string(r.outcome));
    prop("marginal", r.marginal() ? "true" : "false");
    for (const auto& [k, v] : r.metadata) prop(k, v);
    for (const auto& [k, v] : conformity[g]) prop(k, v);
    o << "    </properties>\n";
    for (const auto& c : cases) {
      o << "    <testcase classname=\"" << attr(c.classname) << "\" name=\"" << attr(c.name)
        << "\" time=\"" << seconds(c.ns) << "\"";
      if (c.kind.empty()) {
        o << "/>\n";
        continue;
      }
      o << ">\n      <" << c.kind << " type=\""
        << (c.kind == "failure" ? "FAIL"
            : c.kind == "error" ? "ERROR"
                                : "SKIP")
        << "\" message=\"" << attr(c.message) << "\">" << detail::xml_escape(c.body, false) << "</"
        << c.kind << ">\n    </testcase>\n";
    }
    o << "  </testsuite>\n";
  }
  o << "</testsuites>\n";
  return o.str();
}

}  // namespace ypsrig::reports
