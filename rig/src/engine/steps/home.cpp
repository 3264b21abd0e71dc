// home: every axis to its reference, LEDs off first. A home that is not
// needed (every axis referenced, no alarm) is a move to the home position.
#include "../executor_support.hpp"

namespace ypsrig::rig::engine {

using namespace detail;

Result<void> HardwareExecutor::home(StepContext& ctx, const procedure::HomeStep& h) {
  // The Stage interface homes every axis at once; a subset list in the
  // procedure is accepted (and documented) as "home all".
  if (auto r = dev_.leds.all_off(); !r) return r;
  if (auto r = rest_after_stop(ctx); !r) return r;
  last_target_.reset();
  std::optional<drivers::StagePose> skip_to;
  if (h.reference == procedure::HomeStep::Reference::kIfNeeded)
    if (const auto home = dev_.stage.home_position()) {
      auto st = dev_.stage.poll();
      if (!st) return fail(with_step(st.error(), ctx.step.name));
      if (st->homed() && !st->alarm()) skip_to = *home;
    }
  if (skip_to) {
    // The drives keep their reference (they report it); homing again would
    // only cost its slow search. The record says which it was.
    if (auto j = ctx.log(LogLevel::kInfo,
                         "every axis is referenced: homing skipped, the stage moves to its home "
                         "position");
        !j)
      return fail(j.error());
    ctx.activity(ActivityKind::kMoving);
    if (auto r = dev_.stage.move_to(*skip_to); !r) return fail(with_step(r.error(), ctx.step.name));
  } else {
    ctx.activity(ActivityKind::kHoming);
    if (auto r = dev_.stage.home(); !r) return fail(with_step(r.error(), ctx.step.name));
  }
  auto st = drivers::wait_until_settled(dev_.stage, dev_.clock, opt_.home_timeout, kSettlePoll,
                                        [&ctx] { return ctx.interruption(); });
  if (!st) return fail(with_step(st.error(), ctx.step.name));
  // The next step's tour starts from the nominal home, not from the encoder's
  // last digits there: the order then depends on commanded values only, and
  // a resumed run plans the same order (ties in a symmetric grid would
  // otherwise break on noise).
  last_target_ = dev_.stage.home_position();
  return {};
}

}  // namespace ypsrig::rig::engine
