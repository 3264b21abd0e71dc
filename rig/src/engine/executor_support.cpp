#include "executor_support.hpp"

#include "ypsrig/solver/pose_statistics.hpp"

#include <algorithm>

namespace ypsrig::rig::engine {

namespace detail {

Error with_step(Error e, const std::string& step) {
  if (e.where.empty()) e.where = "step " + step;
  return e;
}

Result<drivers::LineSet> capture_set(drivers::LinearCcdArray& ccd, const PathOptions& opt) {
  auto set = ccd.capture(opt.capture_timeout);
  for (int k = 0; k < opt.capture_retries && !set && set.error().retryable; ++k)
    set = ccd.capture(opt.capture_timeout);
  return set;
}

Result<DarkSet> capture_dark(const StepContext& ctx, const Devices& dev, const PathOptions& opt) {
  ctx.activity(ActivityKind::kCapturingDark);
  if (auto r = dev.leds.all_off(); !r) return fail(r.error());
  auto set = capture_set(dev.ccd, opt);
  if (!set) return fail(set.error());
  DarkSet d;
  d.set = std::move(*set);
  for (const auto& line : d.set.lines) {
    auto ref = solver::prepare_dark_line(line, dev.ccd.geometry());
    if (!ref) return fail(ref.error());
    d.dark.push_back(std::move(*ref));
  }
  return d;
}

LitLed::~LitLed() {
  if (!lit_) return;
  try {
    (void)leds_.all_off();
  } catch (...) {
    // Best effort on an exit path that already carries its error; the
    // executor's safe_state() turns every LED off again.
  }
}

Result<void> LitLed::light(std::size_t led) {
  if (auto r = leds_.set_only(led); !r) return r;
  lit_ = true;
  return {};
}

Result<void> LitLed::off() {
  lit_ = false;
  return leds_.all_off();
}

Result<Flash> flash_and_find(const StepContext& ctx, const Devices& dev, const PathOptions& opt,
                             std::size_t led, const DarkSet& dark, std::size_t units,
                             solver::LineScratch& scratch) {
  ctx.activity(ActivityKind::kFlashing, static_cast<int>(led));
  LitLed lit(dev.leds);
  if (auto r = lit.light(led); !r) return fail(r.error());
  auto set = capture_set(dev.ccd, opt);
  if (auto r = lit.off(); !r) return fail(r.error());
  if (!set) return fail(set.error());
  Flash f;
  f.set = std::move(*set);
  const std::size_t n = std::min({units, f.set.lines.size(), dark.dark.size()});
  for (std::size_t u = 0; u < n; ++u) {
    auto pk =
        solver::process_line(f.set.lines[u], dev.ccd.geometry(), dark.dark[u], opt.peaks, scratch);
    if (!pk) return fail(pk.error());
    f.complete = f.complete && pk->status == solver::PeakStatus::kOk;
    f.peaks.push_back(*pk);
  }
  return f;
}

// The samples of the metric `spec` measures (m.end() for none).
template <class Map>
typename Map::const_iterator samples_of(const Map& m, const procedure::MeasurementSpec& spec) {
  const procedure::MetricInfo* info = procedure::find_metric(spec.metric);
  return info ? m.find(info->id) : m.end();
}

}  // namespace detail

void HardwareExecutor::Samples::finish_repeatability() {
  for (const auto& [k, sp] : led_points)
    if (sp.n >= 2) add(procedure::Metric::kPointRepeatability, sp.rms());
  for (const auto& [k, sp] : positions)
    if (sp.n >= 2) add(procedure::Metric::kPositionRepeatability, sp.rms());
  std::vector<solver::RepeatScatter> pos, att;
  for (const auto& [k, e] : errors) {
    pos.push_back({e.position.n, e.position.m2, e.position_noise});
    att.push_back({e.attitude.n, e.attitude.m2, e.attitude_noise});
  }
  const auto p = solver::stage_repeatability(pos);
  if (p.dof > 0) {
    add(procedure::Metric::kStageRepeatability, p.upper);
    add(procedure::Metric::kStageRepeatabilityAttitude,
        solver::rad2deg(solver::stage_repeatability(att).upper));
  }
}

std::vector<double> HardwareExecutor::Samples::values(
    const std::vector<procedure::MeasurementSpec>& specs) const {
  std::vector<double> out;
  for (const auto& s : specs) {
    const auto it = detail::samples_of(by_metric, s);
    out.push_back(it == by_metric.end() ? StreamingStat{}.value(s.stat) : it->second.value(s.stat));
  }
  return out;
}

std::vector<std::optional<solver::LengthUncertainty>> HardwareExecutor::Samples::uncertainties(
    const std::vector<procedure::MeasurementSpec>& specs) const {
  std::vector<std::optional<solver::LengthUncertainty>> out;
  for (const auto& s : specs) {
    const auto it = detail::samples_of(u_by_metric, s);
    out.push_back(it == u_by_metric.end() ? std::nullopt
                                          : it->second.of(procedure::to_string(s.stat)));
  }
  return out;
}

}  // namespace ypsrig::rig::engine
