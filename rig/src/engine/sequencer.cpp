#include "ypsrig/rig/engine/sequencer.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <istream>
#include <ostream>

#include "ypsrig/rig/operator_text.hpp"

namespace ypsrig::rig::engine {

namespace {

using procedure::OnExhausted;
using procedure::Step;

constexpr Nanoseconds kNoDeadline = Nanoseconds::max();
// Waits are sliced so that a stop request is seen within this.
constexpr Nanoseconds kWaitSlice = std::chrono::milliseconds(100);

// Worse outcomes win when a run's outcome is the combination of its steps.
int severity(Outcome o) {
  switch (o) {
    case Outcome::kPass:
      return 0;
    case Outcome::kFail:
      return 1;
    case Outcome::kError:
      return 2;
    case Outcome::kAborted:
      return 3;
    case Outcome::kRunning:
    // Not produced by the engine (the record's words): as bad as an open step.
    case Outcome::kTimeout:
    case Outcome::kSkip:
    case Outcome::kUnset:
      return 4;
  }
  return 4;
}

Outcome worse(Outcome a, Outcome b) {
  return severity(a) >= severity(b) ? a : b;
}

}  // namespace

const char* to_string(ActivityKind k) {
  switch (k) {
    case ActivityKind::kHoming:
      return "homing";
    case ActivityKind::kMoving:
      return "moving";
    case ActivityKind::kCapturingDark:
      return "capturing-dark";
    case ActivityKind::kFlashing:
      return "flashing";
    case ActivityKind::kSolving:
      return "solving";
    case ActivityKind::kWaiting:
      return "waiting";
    case ActivityKind::kPrompt:
      return "prompt";
  }
  return "unknown";
}

std::optional<Error> StepContext::interruption() const {
  if (control.abort_requested() || (control.terminate_requested() && !in_teardown))
    return Error{ErrorCode::kAborted,
                 control.abort_requested() ? "abort requested" : "terminate requested", false, "",
                 step.name};
  if (deadline != kNoDeadline && clock.now() > deadline)
    return Error{ErrorCode::kTimeout, fmt::format("step '{}' ran past its timeout", step.name),
                 true, "", step.name};
  return std::nullopt;
}

Result<void> StepContext::log(LogLevel level, const std::string& message) const {
  if (!journal) return {};
  return journal->add_log(run, {"", clock.now().count(), level, step.name, attempt, message});
}

bool StepReport::marginal() const {
  return std::any_of(measurements.begin(), measurements.end(),
                     [](const MeasurementResult& m) { return m.verdict.marginal; });
}

bool RunReport::marginal() const {
  return std::any_of(steps.begin(), steps.end(), [](const StepReport& s) { return s.marginal(); });
}

struct Sequencer::Impl {
  Sequencer& s;
  const SequencerOptions& opt;
  RunReport report;
  std::map<std::string, int> attempts;  // per step name, over the whole run
  bool stop_run = false;                // on_exhausted: abort
  bool in_teardown = false;

  bool stopping() const {
    return s.control_.abort_requested() || (s.control_.terminate_requested() && !in_teardown);
  }

  // Records a journal failure as the run's problem: nothing may go unrecorded.
  void journal_check(const Result<void>& r) {
    if (r) return;
    throw std::runtime_error("run journal: " + r.error().describe());
  }

  void log(LogLevel level, const std::string& step, int attempt, const std::string& message) {
    if (s.journal_)
      journal_check(
          s.journal_->add_log(s.run_, {"", s.clock_.now().count(), level, step, attempt, message}));
  }

  // One attempt of a leaf step; returns its outcome and fills `rep`.
  Outcome attempt_leaf(const Step& step, int attempt, Nanoseconds deadline, StepReport& rep) {
    rep.measurements.clear();
    rep.message.clear();
    StepContext ctx{step,       attempt, s.clock_, deadline,    s.control_,
                    s.journal_, s.run_,  0,        in_teardown, &opt.on_pose};
    ctx.on_pose_progress = &opt.on_pose_progress;
    ctx.on_activity = &opt.on_activity;

    if (const auto* w = std::get_if<procedure::WaitStep>(&step.body)) {
      ctx.activity(ActivityKind::kWaiting);
      const Nanoseconds end = s.clock_.now() + w->duration;
      while (s.clock_.now() < end) {
        if (auto e = ctx.interruption()) return from_error(*e, rep);
        s.clock_.sleep_for(std::min(kWaitSlice, end - s.clock_.now()));
      }
      return Outcome::kPass;
    }
    if (const auto* p = std::get_if<procedure::PromptStep>(&step.body))
      return prompt(step, attempt, *p, rep);

    auto values = s.executor_.execute(ctx);
    if (!values) return from_error(values.error(), rep);
    if (auto e = ctx.interruption()) return from_error(*e, rep);
    const auto& specs = declared(step);
    Outcome out = Outcome::kPass;
    for (std::size_t i = 0; i < specs.size(); ++i) {
      const double v = i < values->size() ? (*values)[i] : std::nan("");
      MeasurementResult m{specs[i], v, procedure::evaluate(specs[i].limits, v), std::nullopt, {}};
      if (i < ctx.uncertainties.size()) m.uncertainty = ctx.uncertainties[i];
      const auto& l = specs[i].limits;
      const auto& policy = specs[i].decision;
      m.decision = solver::decide(policy.rule, policy.guard_band, procedure::tolerance_of(l), v,
                                  m.uncertainty ? m.uncertainty->standard : 0.0,
                                  m.uncertainty ? m.uncertainty->expanded : 0.0);
      if (policy.rule == solver::DecisionRule::kGuarded) {
        m.verdict.pass = m.decision.decision == solver::Decision::kAccept;
        m.verdict.marginal = m.verdict.marginal && m.verdict.pass;
      }
      if (!m.verdict.pass) {
        out = Outcome::kFail;
        if (rep.message.empty())
          rep.message =
              m.decision.decision == solver::Decision::kInconclusive
                  ? fmt::format("{} = {:g} {} inconclusive against {} (U = {:g}, {} rule)",
                                m.spec.name, v, m.spec.unit, procedure::log_text(l),
                                m.uncertainty ? m.uncertainty->expanded : 0.0,
                                solver::to_string(policy.rule))
                  : fmt::format("{} = {:g} {} outside {}", m.spec.name, v, m.spec.unit,
                                procedure::log_text(l));
      }
      rep.measurements.push_back(m);
    }
    return out;
  }

  // True when the attempt failed only by inconclusive decisions that ask for a retest.
  static bool retest_requested(const StepReport& rep) {
    bool any = false;
    for (const auto& m : rep.measurements) {
      if (m.verdict.pass) continue;
      if (m.decision.decision != solver::Decision::kInconclusive ||
          m.spec.decision.inconclusive != procedure::OnInconclusive::kRetest)
        return false;
      any = true;
    }
    return any;
  }

  static const std::vector<procedure::MeasurementSpec>& declared(const Step& step) {
    static const std::vector<procedure::MeasurementSpec> kNone;
    return std::visit(
        [](const auto& b) -> const std::vector<procedure::MeasurementSpec>& {
          if constexpr (requires { b.measurements; })
            return b.measurements;
          else
            return kNone;
        },
        step.body);
  }

  Outcome from_error(const Error& e, StepReport& rep) {
    rep.message = e.describe();
    if (e.code != ErrorCode::kAborted) return Outcome::kError;
    // A stop request: LEDs off and the stage stopped now, not after the
    // journal and the rest of the run have been wound down (teardown follows).
    s.executor_.safe_state();
    return Outcome::kAborted;
  }

  Outcome prompt(const Step& step, int attempt, const procedure::PromptStep& p, StepReport& rep) {
    const std::string key = p.into.empty() ? step.name : p.into;
    std::string answer;
    const char* from = "the command line";
    if (auto it = opt.answers.find(key); it != opt.answers.end()) {
      answer = it->second;
    } else if (opt.batch || (!opt.in && !opt.ask)) {
      rep.message = fmt::format("no answer for prompt '{}' (batch mode: pass --answer {}=VALUE)",
                                p.text, key);
      log(LogLevel::kError, step.name, attempt, "prompt '" + p.text + "': " + rep.message);
      return Outcome::kError;
    } else {
      from = "the operator";
      const SequencerOptions::Refused refused = [&](const std::string& bad,
                                                    const std::string& why) {
        log(LogLevel::kWarning, step.name, attempt,
            fmt::format("prompt '{}': answer '{}' {}; asked again", p.text, printable(bad), why));
      };
      auto typed =
          opt.ask ? opt.ask(step, p, refused)
                  : ask_operator(*opt.in, opt.out, p.text, p.pattern, opt.prompt_asks, refused);
      if (!typed) {
        rep.message = "no answer (end of input)";
        log(LogLevel::kError, step.name, attempt, "prompt '" + p.text + "': " + rep.message);
        return Outcome::kError;
      }
      answer = std::move(*typed);
    }
    log(LogLevel::kInfo, step.name, attempt,
        fmt::format("prompt '{}': answer '{}' ({}, into {})", p.text, printable(answer), from,
                    key));
    if (auto why = answer_problem(answer, p.pattern)) {
      rep.message = fmt::format("answer '{}' {}", printable(answer), *why);
      return Outcome::kFail;
    }
    report.fields[key] = answer;
    return Outcome::kPass;
  }

  // A step with its retries; returns the outcome that counts for the run.
  // `group`: the section and the enclosing groups, dot-separated.
  Outcome run_step(const Step& step, const std::string& section, const std::string& group,
                   Nanoseconds outer_deadline) {
    int max_attempts = 1 + (step.retry ? step.retry->limit : 0);
    bool retested = false;
    const std::size_t slot = report.steps.size();
    report.steps.push_back({step.name, step.kind(), section, 0, Outcome::kRunning, true, "", {}});
    Outcome out = Outcome::kRunning;
    for (int k = 1; k <= max_attempts; ++k) {
      const int attempt = ++attempts[step.name];
      Nanoseconds deadline = outer_deadline;
      if (step.timeout) deadline = std::min(deadline, s.clock_.now() + Nanoseconds(*step.timeout));
      journal::StepRecord jr;  // outcome RUNNING until finish_step
      jr.step = step.name;
      jr.kind = step.kind();
      jr.attempt = attempt;
      jr.started_ns = s.clock_.now().count();
      jr.section = section;
      jr.group = group;
      if (s.journal_) journal_check(s.journal_->begin_step(s.run_, jr));
      if (opt.on_step_begin) opt.on_step_begin(step.name);

      StepReport rep{step.name, step.kind(), section, k, Outcome::kRunning, true, "", {}};
      if (const auto* g = std::get_if<procedure::GroupStep>(&step.body)) {
        out = Outcome::kPass;
        for (const auto& child : g->steps) {
          const Outcome c = run_step(child, section, group + "." + step.name, deadline);
          out = worse(out, c);
          if (c == Outcome::kError || c == Outcome::kAborted || stop_run || stopping()) break;
        }
        if (out != Outcome::kPass) rep.message = "a step of the group did not pass";
      } else {
        try {
          out = attempt_leaf(step, attempt, deadline, rep);
        } catch (const std::exception& e) {
          rep.message = std::string("unexpected error: ") + e.what();
          out = Outcome::kError;
        }
      }
      // A step that overran its own deadline is an error even if it finished.
      if (out != Outcome::kAborted && step.timeout && s.clock_.now() > deadline) {
        out = Outcome::kError;
        rep.message = fmt::format("timeout: step '{}' took longer than {} ms", step.name,
                                  step.timeout->count());
      }
      rep.outcome = out;
      jr.outcome = out;
      jr.message = rep.message;
      jr.finished_ns = s.clock_.now().count();
      if (s.journal_) {
        for (const auto& m : rep.measurements) {
          journal::MeasurementRecord mr;
          mr.step = step.name;
          mr.attempt = attempt;
          mr.name = m.spec.name;
          mr.value = m.value;
          mr.unit = m.spec.unit;
          mr.limits = m.spec.limits;
          mr.statistic = procedure::to_string(m.spec.stat);
          mr.outcome = m.verdict.pass ? Outcome::kPass : Outcome::kFail;
          mr.marginal = m.verdict.marginal;
          if (m.uncertainty) {
            // The solver's budget (with its systematic flags) as the record keeps it.
            journal::Uncertainty u{m.uncertainty->standard,
                                   m.uncertainty->expanded,
                                   m.uncertainty->coverage_factor,
                                   {}};
            for (const auto& b : m.uncertainty->budget) u.budget.push_back({b.source, b.standard});
            mr.uncertainty = std::move(u);
          }
          const auto& policy = m.spec.decision;
          mr.decision = {solver::to_string(policy.rule),
                         policy.rule == solver::DecisionRule::kGuarded ? policy.guard_band : 0,
                         m.decision.acceptance.lower,
                         m.decision.acceptance.upper,
                         m.decision.pfa,
                         solver::to_string(m.decision.decision)};
          journal_check(s.journal_->add_measurement(s.run_, mr));
        }
        journal_check(s.journal_->finish_step(s.run_, jr));
      }
      report.steps[slot].attempts = k;
      report.steps[slot].outcome = out;
      report.steps[slot].message = rep.message;
      report.steps[slot].measurements = rep.measurements;
      if (opt.on_step) opt.on_step(report.steps[slot]);

      if (out != Outcome::kPass)
        log(out == Outcome::kFail      ? LogLevel::kWarning
            : out == Outcome::kAborted ? LogLevel::kWarning
                                       : LogLevel::kError,
            step.name, attempt,
            fmt::format("{} ({}, attempt {} of {}): {}{}", step.name, step.kind(), k, max_attempts,
                        to_string(out), rep.message.empty() ? "" : " -- " + rep.message));
      else if (k > 1)
        log(LogLevel::kInfo, step.name, attempt,
            fmt::format("{} passed on attempt {} of {} (recovered)", step.name, k, max_attempts));
      if (out == Outcome::kPass || out == Outcome::kAborted || stopping()) break;
      if (!retested && retest_requested(rep)) {
        retested = true;
        ++max_attempts;
        log(LogLevel::kWarning, step.name, attempt,
            fmt::format("{}: inconclusive under the guarded rule: retest once (attempt {} of {})",
                        step.name, k + 1, max_attempts));
        continue;
      }
      if (k < max_attempts && step.retry) {
        log(LogLevel::kWarning, step.name, attempt,
            fmt::format("retrying {} in {:g} s (attempt {} of {})", step.name,
                        std::chrono::duration<double>(step.retry->delay).count(), k + 1,
                        max_attempts));
        if (step.retry->delay.count() > 0) s.clock_.sleep_for(step.retry->delay);
      }
    }
    if (step.retry && (out == Outcome::kFail || out == Outcome::kError))
      log(out == Outcome::kFail ? LogLevel::kWarning : LogLevel::kError, step.name,
          attempts[step.name],
          fmt::format("{}: {} attempts did not pass; on_exhausted: {}", step.name,
                      report.steps[slot].attempts, procedure::to_string(step.retry->on_exhausted)));
    if (out == Outcome::kFail || out == Outcome::kError) {
      const OnExhausted on = step.retry ? step.retry->on_exhausted : OnExhausted::kFail;
      if (step.retry && on == OnExhausted::kError) out = Outcome::kError;
      if (step.retry && on == OnExhausted::kAbort) {
        stop_run = true;
        out = Outcome::kAborted;
      }
      if (step.retry && on == OnExhausted::kContinue) {
        report.steps[slot].counts = false;
        return Outcome::kPass;
      }
      report.steps[slot].outcome = out;
    }
    return out;
  }

  // Runs a section; returns its combined outcome. `stop_on` decides when the
  // section ends early.
  Outcome run_section(const std::vector<Step>& steps, const char* name, bool stop_on_fail) {
    Outcome out = Outcome::kPass;
    for (const auto& step : steps) {
      if (stopping()) return worse(out, Outcome::kAborted);
      const Outcome o = run_step(step, name, name, kNoDeadline);
      out = worse(out, o);
      if (report.message.empty() && o != Outcome::kPass)
        report.message =
            fmt::format("{} '{}': {}", to_string(o), step.name,
                        report.steps.back().message.empty() ? std::string("see the step's record")
                                                            : report.steps.back().message);
      if (o == Outcome::kError || o == Outcome::kAborted || stop_run) break;
      if (stop_on_fail && o != Outcome::kPass) break;
    }
    return out;
  }
};

Sequencer::Sequencer(const procedure::Procedure& procedure, StepExecutor& executor,
                     drivers::Clock& clock, RunControl& control, journal::Journal* journal,
                     journal::RunId run)
    : procedure_(procedure),
      executor_(executor),
      clock_(clock),
      control_(control),
      journal_(journal),
      run_(run) {}

RunReport Sequencer::run(const SequencerOptions& options) {
  Impl im{*this, options, {}, {}, false};
  Outcome out = Outcome::kPass;
  try {
    const Outcome setup = im.run_section(procedure_.setup, "setup", /*stop_on_fail=*/true);
    out = setup;
    if (setup == Outcome::kPass && !im.stop_run)
      out = worse(out, im.run_section(procedure_.main, "main", false));
    if (control_.terminate_requested() || im.stop_run) out = worse(out, Outcome::kAborted);
  } catch (const std::exception& e) {  // the journal failed: stop measuring
    out = Outcome::kError;
    if (im.report.message.empty()) im.report.message = e.what();
  }
  if (control_.stop_requested()) {
    try {
      im.log(LogLevel::kWarning, "", 0,
             control_.abort_requested() ? "abort requested: straight to the safe state"
                                        : "terminate requested: teardown runs");
    } catch (const std::exception&) {
      // The journal's own failure is already the run's problem.
    }
  }
  if (!control_.abort_requested()) {
    // Teardown runs whatever happened (terminate included); its own stop
    // requests are ignored except abort.
    im.report.teardown_ran = true;
    im.in_teardown = true;
    try {
      Outcome td = Outcome::kPass;
      for (const auto& step : procedure_.teardown) {
        if (control_.abort_requested()) break;
        const Outcome o = im.run_step(step, "teardown", "teardown", kNoDeadline);
        td = worse(td, o == Outcome::kAborted ? Outcome::kError : o);
      }
      if (td != Outcome::kPass && severity(out) < severity(Outcome::kError)) out = Outcome::kError;
    } catch (const std::exception& e) {
      out = worse(out, Outcome::kError);
      if (im.report.message.empty()) im.report.message = e.what();
    }
  }
  if (control_.abort_requested()) out = Outcome::kAborted;
  executor_.safe_state();
  im.report.outcome = out;
  if (out == Outcome::kAborted && im.report.message.empty())
    im.report.message = control_.abort_requested() ? "aborted" : "terminated";
  return std::move(im.report);
}

}  // namespace ypsrig::rig::engine
