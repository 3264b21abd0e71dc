// The procedure's top-level sections beside its steps: `requires:` and the
// `qualification:` policy (procedures/README.md, "Top level" and "Rig
// qualification").
#include "loader_parts.hpp"

namespace ypsrig::rig::procedure::detail {

Requirements parse_requirements(const YamlNode& r) {
  r.expect_keys({"sensor", "min_leds"});
  Requirements q;
  if (auto s = r.find("sensor")) {
    q.sensor = s->as_string();
    if (q.sensor != "yps") s->fail("'yps' (the one sensor type supported)");
  }
  if (auto m = r.find("min_leds")) {
    const long long k = m->as_int("an LED count from 2 to 1000");
    if (k < 2 || k > 1000) m->fail("an LED count from 2 to 1000");
    q.min_leds = static_cast<int>(k);
  }
  return q;
}

// A qualification is re-established at least every ten years.
constexpr long long kMaxValidDays = 3650;

QualificationPolicy parse_qualification_policy(const YamlNode& n) {
  n.expect_keys({"writes", "valid_days", "missing", "expired"});
  QualificationPolicy q;
  if (auto w = n.find("writes")) {
    q.writes = w->as_string("a file name in the run's output folder");
    if (q.writes.empty() || q.writes.find('/') != std::string::npos || q.writes == "." ||
        q.writes == "..")
      w->fail("a file name in the run's output folder (no '/')");
    const auto d = n.find("valid_days");
    if (!d) n.at("valid_days");  // throws: a written qualification says how long it holds
    const long long days = d->as_int("a number of days from 1 to 3650");
    if (days < 1 || days > kMaxValidDays) d->fail("a number of days from 1 to 3650");
    q.valid_days = static_cast<int>(days);
  } else if (auto d = n.find("valid_days")) {
    d->fail("no valid_days without writes (only a written qualification has a validity)");
  }
  using Missing = QualificationPolicy::Missing;
  using Expired = QualificationPolicy::Expired;
  if (auto m = n.find("missing"))
    q.missing = m->as_choice<Missing>(
        {{"accept", Missing::kAccept}, {"warn", Missing::kWarn}, {"refuse", Missing::kRefuse}},
        "one of accept, warn, refuse");
  if (auto e = n.find("expired"))
    q.expired = e->as_choice<Expired>({{"refuse", Expired::kRefuse}, {"warn", Expired::kWarn}},
                                      "one of refuse, warn");
  if (!q.writes.empty() && (n.has("missing") || n.has("expired")))
    n.fail("writes alone: a procedure that writes a qualification uses none (no missing/expired)");
  return q;
}

}  // namespace ypsrig::rig::procedure::detail
