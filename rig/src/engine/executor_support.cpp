#include "executor_support.hpp"

#include "ypsrig/solver/pose_statistics.hpp"

#include <algorithm>

namespace ypsrig::rig::engine {

namespace detail {

Error with_step(Error e, const std::string& step) {
  if (e.where.empty()) e.where = "step " + step;
  return e;
}

namespace {
// A first attempt's retryable error retried with whole captures, at most
// opt.capture_retries times.
Result<drivers::LineSet> retried(Result<drivers::LineSet> set, drivers::LinearCcdArray& ccd,
                                 const PathOptions& opt) {
  for (int k = 0; k < opt.capture_retries && !set && set.error().retryable; ++k)
    set = ccd.capture(opt.capture_timeout);
  return set;
}
}  // namespace

Result<drivers::LineSet> capture_set(drivers::LinearCcdArray& ccd, const PathOptions& opt) {
  return retried(ccd.capture(opt.capture_timeout), ccd, opt);
}

Result<drivers::LineSet> capture_dark_set(const StepContext& ctx, const Devices& dev,
                                          const PathOptions& opt) {
  ctx.activity(ActivityKind::kCapturingDark);
  if (auto r = dev.leds.all_off(); !r) return fail(r.error());
  return capture_set(dev.ccd, opt);
}

Result<DarkSet> prepare_dark(drivers::LineSet set, const solver::CcdGeometry& ccd) {
  DarkSet d;
  d.set = std::move(set);
  for (const auto& line : d.set.lines) {
    auto ref = solver::prepare_dark_line(line, ccd);
    if (!ref) return fail(ref.error());
    d.dark.push_back(std::move(*ref));
  }
  return d;
}

Result<DarkSet> capture_dark(const StepContext& ctx, const Devices& dev, const PathOptions& opt) {
  auto set = capture_dark_set(ctx, dev, opt);
  if (!set) return fail(set.error());
  return prepare_dark(std::move(*set), dev.ccd.geometry());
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

LitCapture::~LitCapture() {
  if (!begun_ || begin_error_) return;
  try {
    (void)dev_.ccd.finish_capture();
  } catch (...) {
    // Best effort, as LitLed's (whose destructor turns the LED off next).
  }
}

Result<void> LitCapture::begin(const StepContext& ctx, std::size_t led) {
  if (begun_)
    return fail(Error{ErrorCode::kState, "a flash is already begun", false, "", "capture"});
  ctx.activity(ActivityKind::kFlashing, static_cast<int>(led));
  if (auto r = lit_.light(led); !r) return r;
  if (auto r = dev_.ccd.begin_capture(opt_.capture_timeout); !r) {
    if (!r.error().retryable || opt_.capture_retries <= 0) {
      (void)lit_.off();
      return r;
    }
    begin_error_ = r.error();
  }
  begun_ = true;
  return {};
}

Result<drivers::LineSet> LitCapture::finish() {
  if (!begun_)
    return fail(Error{ErrorCode::kState, "no flash begun", false, "", "capture"});
  begun_ = false;
  auto set = retried(
      begin_error_ ? Result<drivers::LineSet>(fail(*begin_error_)) : dev_.ccd.finish_capture(),
      dev_.ccd, opt_);
  begin_error_.reset();
  if (auto r = lit_.off(); !r) return fail(r.error());
  return set;
}

Result<Flash> find_lines(drivers::LineSet set, const Devices& dev, const PathOptions& opt,
                         const DarkSet& dark, std::size_t units, solver::LineScratch& scratch) {
  Flash f;
  f.set = std::move(set);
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

Result<Flash> flash_and_find(const StepContext& ctx, const Devices& dev, const PathOptions& opt,
                             std::size_t led, const DarkSet& dark, std::size_t units,
                             solver::LineScratch& scratch) {
  LitCapture flash(dev, opt);
  if (auto r = flash.begin(ctx, led); !r) return fail(r.error());
  auto set = flash.finish();
  if (!set) return fail(set.error());
  return find_lines(std::move(*set), dev, opt, dark, units, scratch);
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
