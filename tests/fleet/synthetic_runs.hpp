// Finished runs written straight into a real journal (no rig): what the fleet
// tests and the bench push. One measure step "acc" with the given
// measurements (limits [0, max]) and `poses` poses.
#pragma once

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/rig/journal/journal.hpp"

namespace ypsrig::testing {

struct SyntheticMeasurement {
  std::string name;
  double value = 0;
  double max = 3.0;  // limit [0, max]
  // Conformity: an expanded uncertainty U (k = 2, budget "image_noise" only)
  // judged by the guarded rule; nullopt = none (simple rule, as a count).
  std::optional<double> expanded_uncertainty{};
};

struct SyntheticRun {
  std::string serial, station, started_utc;  // started_utc ISO-8601 UTC
  std::vector<SyntheticMeasurement> measurements;
  int poses = 2;
  std::string procedure = "yps-acceptance";
};

// The run's journal id; throws on a journal error (a broken test setup).
inline rig::journal::RunId journal_run(rig::journal::Journal& j, const SyntheticRun& s) {
  namespace jr = rig::journal;
  auto check = [](const auto& r) {
    if (!r) throw std::runtime_error(r.error().describe());
  };
  jr::RunIdentity id;
  id.procedure_name = s.procedure;
  id.procedure_version = "3";
  id.serial = s.serial;
  id.station = s.station;
  id.operator_name = "op";
  id.software_version = "test";
  id.procedure_sha256 = std::string(64, 'a');
  id.rig_sha256 = std::string(64, 'b');
  id.started_utc = s.started_utc;
  auto run = j.begin_run(id);
  check(run);
  jr::StepRecord st{"acc", "measure", 1, jr::Outcome::kRunning, "", 0, 0, "main", "main", "", ""};
  check(j.begin_step(*run, st));
  bool pass = true;
  for (const auto& m : s.measurements) {
    jr::MeasurementRecord r;
    r.step = "acc";
    r.name = m.name;
    r.value = m.value;
    r.unit = "mm";
    r.limits.min = 0.0;
    r.limits.max = m.max;
    r.statistic = "max";
    r.outcome = m.value >= 0 && m.value <= m.max ? jr::Outcome::kPass : jr::Outcome::kFail;
    if (m.expanded_uncertainty) {
      const double u = *m.expanded_uncertainty / 2;
      r.uncertainty = jr::Uncertainty{u, 2 * u, 2, {{"image_noise", u}}};
      r.decision.rule = "guarded";
      r.decision.guard_band = 1;
      r.decision.acceptance_min = 0.0;
      r.decision.acceptance_max = m.max - 2 * u;
      r.decision.outcome = m.value <= m.max - 2 * u ? "accept" : "inconclusive";
    }
    pass = pass && r.outcome == jr::Outcome::kPass;
    check(j.add_measurement(*run, r));
  }
  for (int k = 0; k < s.poses; ++k) {
    jr::PoseRecord p;
    p.step = "acc";
    p.index = k;
    p.commanded = {1.0 * k, 2, 3, 0, 0, 0};
    p.actual = p.commanded;
    p.truth = {1.0 * k, 2, 3, 1, 0, 0, 0};
    p.solved = {1.0 * k + 0.01, 2, 3, 1, 0, 0, 0};
    p.status = "ok";
    p.position_uncertainty_mm = 0.05 * (k + 1);
    p.t_ns = 1000 * k;
    check(j.commit_pose(*run, p));
  }
  st.outcome = pass ? jr::Outcome::kPass : jr::Outcome::kFail;
  st.finished_ns = 5000;
  check(j.finish_step(*run, st));
  check(j.finish_run(*run, st.outcome, ""));
  return *run;
}

}  // namespace ypsrig::testing
