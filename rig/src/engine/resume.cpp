#include "ypsrig/rig/engine/resume.hpp"

#include <fmt/format.h>
#include <map>
#include <vector>

#include "ypsrig/rig/operator_text.hpp"

namespace ypsrig::rig::engine {

namespace {

Error refused(std::string message) {
  return Error{ErrorCode::kInvalidArgument, std::move(message), false, "", "--resume"};
}

}  // namespace

Result<ResumePlan> plan_resume(journal::Journal& journal, const std::string& which,
                               const journal::RunIdentity& id,
                               const std::string& calibration_sha256) {
  ResumePlan plan;
  if (which == "last") {
    auto runs = journal.runs();
    if (!runs) return fail(runs.error());
    if (runs->empty()) return fail(refused("--resume last: the journal has no run to resume"));
    plan.from = runs->back().id;
  } else {
    std::size_t used = 0;
    try {
      plan.from = std::stoll(which, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != which.size() || plan.from <= 0)
      return fail(refused("--resume " + which + ": expected a run number or 'last'"));
  }
  const std::string what = fmt::format("--resume {}", plan.from);
  auto old = journal.run(plan.from);
  if (!old) {
    if (old.error().code == ErrorCode::kInvalidArgument)
      return fail(refused(what + ": " + old.error().message));
    return fail(old.error());
  }
  if (old->outcome == Outcome::kPass || old->outcome == Outcome::kFail)
    return fail(refused(
        fmt::format("{}: the run already finished ({}); nothing to resume (start a new run)", what,
                    journal::to_string(old->outcome))));
  auto by = journal.resumed_by(plan.from);
  if (!by) return fail(by.error());
  if (*by)
    return fail(refused(
        fmt::format("{}: the run was already resumed as run {}; resume that one (or --resume last)",
                    what, **by)));
  if (old->identity.procedure_sha256 != id.procedure_sha256 ||
      old->identity.rig_sha256 != id.rig_sha256)
    return fail(refused(what + ": the procedure or the rig file differs from the run's (sha256); "
                               "resume needs the same files"));
  if (old->identity.sensor_sha256 != id.sensor_sha256)
    return fail(refused(what + ": the sensor file differs from the run's (sha256); resume needs "
                               "the same files"));
  // The LEDs and budget terms the run measured with.
  if (old->identity.qualification_sha256 != id.qualification_sha256)
    return fail(refused(
        what + ": the rig qualification differs from the run's (" +
        (old->identity.qualification_sha256.empty() ? "none"
                                                    : "sha256 " + old->identity.qualification_sha256) +
        ", now " + (id.qualification_sha256.empty() ? "none" : "sha256 " + id.qualification_sha256) +
        "); resume needs the same qualification"));
  // Another unit's poses must never count for this one.
  if (old->identity.serial != id.serial)
    return fail(refused(fmt::format(
        "{}: the serial differs from the run's ({}, now {}); a resume continues the same unit",
        what, old->identity.serial.empty() ? "none" : printable(old->identity.serial),
        id.serial.empty() ? "none" : printable(id.serial))));
  // The sensor model the run measured with from its start: a calibration
  // file's hash, or none (the rig's nominal sensor). A run journaled without
  // its models (an older ypsrig) has nothing to compare.
  auto models = journal.sensor_models(plan.from);
  if (!models) return fail(models.error());
  if (!models->empty()) {
    const auto& first = models->front();
    const std::string was = first.source == "calibration" ? first.sha256 : "";
    if (was != calibration_sha256)
      return fail(refused(
          what + ": the calibration differs from the run's (" +
          (was.empty() ? "it measured with the rig's nominal sensor" : "sha256 " + was) + ", now " +
          (calibration_sha256.empty() ? "none" : "sha256 " + calibration_sha256) +
          "); resume needs the same calibration file"));
  }

  std::vector<journal::RunId> chain{plan.from};
  for (;;) {
    auto prev = journal.resumed_from(chain.back());
    if (!prev) return fail(prev.error());
    if (!*prev) break;
    chain.push_back(**prev);
  }
  std::map<std::pair<std::string, int>, std::map<std::int64_t, journal::PoseRecord>> merged;
  for (auto run = chain.rbegin(); run != chain.rend(); ++run) {
    auto steps = journal.steps(*run);
    if (!steps) return fail(steps.error());
    for (const auto& st : *steps) {
      auto poses = journal.poses(*run, st.step, st.attempt, true);
      if (!poses) return fail(poses.error());
      for (auto& p : *poses) merged[{st.step, st.attempt}][p.index] = std::move(p);
    }
  }
  for (auto& [key, by_index] : merged) {
    std::vector<journal::PoseRecord> poses;
    for (auto& [index, p] : by_index) {
      if (index != static_cast<std::int64_t>(poses.size())) break;
      poses.push_back(std::move(p));
    }
    if (poses.empty()) continue;
    plan.poses += static_cast<std::int64_t>(poses.size());
    plan.tokens = !poses.back().rig_state.empty();
    plan.replay[key] = std::move(poses);
  }
  return plan;
}

}  // namespace ypsrig::rig::engine
