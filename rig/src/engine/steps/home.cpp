// home: every axis to its reference, LEDs off first.
#include "../executor_support.hpp"

namespace ypsrig::rig::engine {

using namespace detail;

Result<void> HardwareExecutor::home(StepContext& ctx, const procedure::HomeStep&) {
  // The Stage interface homes every axis at once; a subset list in the
  // procedure is accepted (and documented) as "home all".
  if (auto r = dev_.leds.all_off(); !r) return r;
  if (auto r = rest_after_stop(ctx); !r) return r;
  last_target_.reset();
  ctx.activity(ActivityKind::kHoming);
  if (auto r = dev_.stage.home(); !r) return fail(with_step(r.error(), ctx.step.name));
  auto st = drivers::wait_until_settled(dev_.stage, dev_.clock, opt_.home_timeout, kSettlePoll,
                                        [&ctx] { return ctx.interruption(); });
  if (!st) return fail(with_step(st.error(), ctx.step.name));
  return {};
}

}  // namespace ypsrig::rig::engine
