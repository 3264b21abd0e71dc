// check: the dark level and every predicted LED's line image at the current
// stage position, no motion.
#include "../executor_support.hpp"
#include "ypsrig/solver/fov.hpp"

namespace ypsrig::rig::engine {

using namespace detail;
using procedure::Metric;

Result<std::vector<double>> HardwareExecutor::check(StepContext& ctx,
                                                    const procedure::CheckStep& c) {
  Samples s;
  auto st = dev_.stage.poll();
  if (!st) return fail(st.error());
  const auto T = model_.T_world_body(st->actual);
  const auto& ccd = dev_.ccd.geometry();
  auto dark = capture_dark(ctx, dev_, opt_);
  if (!dark) return fail(dark.error());
  solver::LineScratch scratch(ccd);
  for (const auto& line : dark->set.lines) {
    auto ref = solver::raw_to_signal(line, ccd, {}, scratch.signal);
    if (!ref) return fail(ref.error());
    double sum = 0;
    for (float v : scratch.signal) sum += v;
    s.add(Metric::kDarkLevel, sum / double(scratch.signal.size()));
  }
  int seen = 0;
  for (std::size_t led : solver::visible_leds(model_.sensor, T, model_.leds_world_mm)) {
    if (auto e = ctx.interruption()) return fail(*e);
    // Every line of the set, whatever the model's unit count.
    auto flash = flash_and_find(ctx, dev_, opt_, led, *dark, dark->dark.size(), scratch);
    if (!flash) return fail(flash.error());
    for (const auto& pk : flash->peaks) s.add(Metric::kPeakSnr, pk.snr);
    seen += flash->complete ? 1 : 0;
  }
  s.add(Metric::kLedsSeen, seen);
  return s.values(c.measurements);
}

}  // namespace ypsrig::rig::engine
