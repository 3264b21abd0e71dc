// The rig qualification a run measures with (run_files.hpp).
#include <fmt/format.h>

#include "run_files.hpp"
#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::rig::session_files {

using Policy = procedure::QualificationPolicy;
using journal::LogLevel;

std::vector<QualificationNote> use_qualification(const procedure::Procedure& proc,
                                                 const std::string& requested, RigDescription& desc,
                                                 journal::RunIdentity& id) {
  const Policy& policy = proc.qualification;
  std::vector<QualificationNote> notes;
  std::optional<QualificationFile> q = desc.qualification;
  std::string path = desc.qualification_file;
  if (!requested.empty()) {
    if (!policy.writes.empty())
      throw ConfigError(kCommandLine, "--qualification", requested,
                        "no qualification: procedure '" + proc.name +
                            "' writes one, measuring with the rig file's LED survey");
    q = load_qualification_file(requested);
    path = requested;
    if (const auto why = qualification_mismatch(*q, desc.name, led_names(desc.leds)); !why.empty())
      throw ConfigError(
          kCommandLine, "--qualification", requested,
          "a qualification of rig '" + desc.name + "' and its LED bank (" + why + ")");
  }
  desc.qualification_file.clear();
  id.qualification_status = "none";
  if (!policy.writes.empty()) {
    if (q)
      notes.push_back({LogLevel::kInfo, "the rig's qualification " + path +
                                            " is not used: this procedure establishes a new one "
                                            "from the rig file's LED survey"});
    return notes;
  }
  if (!q) {
    if (policy.missing == Policy::Missing::kRefuse)
      throw ConfigError({desc.file, 0, 0}, "qualification", "none",
                        "a rig qualification: procedure '" + proc.name +
                            "' refuses a rig without one (qualification: {missing: refuse}); give "
                            "the rig file `qualification: FILE` or run with --qualification FILE");
    if (policy.missing == Policy::Missing::kWarn)
      notes.push_back({LogLevel::kWarning,
                       "the rig has no qualification: it measures with the rig file's LED survey "
                       "and uncertainty alone (run procedures/rig-qualification.yaml)"});
    return notes;
  }

  const bool old = expired(*q, utc_now_millis());
  if (old && policy.expired == Policy::Expired::kRefuse)
    throw ConfigError({path, 0, 0}, "valid_until_utc", q->valid_until_utc,
                      "a qualification still valid now (" + utc_now() +
                          "): re-qualify the rig (procedures/rig-qualification.yaml)");
  for (std::size_t j = 0; j < desc.leds.leds.size(); ++j) {
    desc.leds.leds[j].position_world_mm = q->leds[j].position_world_mm;
    desc.leds.leds[j].survey_uncertainty_mm = q->leds[j].u_mm;
  }
  if (q->stage_position_mm || q->stage_attitude_deg)
    desc.uncertainty.extra.push_back({"stage repeatability (qualification)",
                                      q->stage_position_mm.value_or(0),
                                      solver::deg2rad(q->stage_attitude_deg.value_or(0))});
  desc.qualification_file = path;
  id.qualification_path = absolute_or_empty(path);
  id.qualification_sha256 = sha_or_empty(path);
  id.qualification_utc = q->qualified_utc;
  id.qualification_valid_until = q->valid_until_utc;
  id.qualification_status = old ? "expired" : "valid";
  notes.push_back(
      {LogLevel::kInfo,
       fmt::format("measuring with rig qualification {} of {} (valid until {}): its {} LED "
                   "positions; stage repeatability {} mm, {} deg (1 sigma) in the budget",
                   path, q->qualified_utc, q->valid_until_utc, q->leds.size(),
                   q->stage_position_mm ? fmt::format("{:.4g}", *q->stage_position_mm) : "-",
                   q->stage_attitude_deg ? fmt::format("{:.4g}", *q->stage_attitude_deg) : "-")});
  if (old)
    notes.push_back({LogLevel::kWarning, "the rig qualification " + path + " expired on " +
                                             q->valid_until_utc + "; used because procedure '" +
                                             proc.name + "' says qualification: {expired: warn}"});
  return notes;
}

QualificationFile qualification_of_run(const procedure::Procedure& proc, const RigDescription& desc,
                                       const journal::RunIdentity& id, const std::string& uuid,
                                       journal::RunId run, const std::string& journal_path,
                                       const std::string& calibration_path,
                                       const engine::RigModel& model,
                                       const engine::RunReport& report, std::int64_t now_millis) {
  constexpr std::int64_t kDayMs = 86'400'000;
  QualificationFile q;
  q.qualified_utc = iso_utc(now_millis);
  q.valid_until_utc = iso_utc(now_millis + std::int64_t(proc.qualification.valid_days) * kDayMs);
  q.rig = {desc.name, "", id.rig_path, id.rig_sha256};
  q.procedure = {proc.name, proc.version, id.procedure_path, id.procedure_sha256};
  q.calibration = {"", "", absolute_or_empty(calibration_path), sha_or_empty(calibration_path)};
  q.run_uuid = uuid;
  q.run_id = run;
  q.journal = absolute_or_empty(journal_path);
  q.software_version = id.software_version;
  for (std::size_t j = 0; j < desc.leds.leds.size() && j < model.leds_world_mm.size(); ++j)
    q.leds.push_back(
        {desc.leds.leds[j].name, model.leds_world_mm[j], engine::led_survey_sigma_mm(model, j)});
  for (const auto& st : report.steps) {
    if (!st.counts) continue;
    for (const auto& m : st.measurements) {
      q.results.push_back({st.step, m.spec.name, m.spec.unit, m.value});
      if (m.spec.metric == "stage_repeatability_mm") q.stage_position_mm = m.value;
      if (m.spec.metric == "stage_repeatability_deg") q.stage_attitude_deg = m.value;
    }
  }
  return q;
}

}  // namespace ypsrig::rig::session_files
