#include "ypsrig/drivers/stage.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace ypsrig::drivers {

const char* to_string(MotionState s) {
  switch (s) {
    case MotionState::kIdle:
      return "idle";
    case MotionState::kHoming:
      return "homing";
    case MotionState::kMoving:
      return "moving";
    case MotionState::kAlarm:
      return "alarm";
  }
  return "?";
}

bool StageStatus::homed() const {
  for (const auto& a : axes)
    if (!a.homed) return false;
  return !axes.empty();
}

bool StageStatus::settled() const {
  if (motion != MotionState::kIdle) return false;
  for (const auto& a : axes)
    if (!a.in_position || a.moving) return false;
  return true;
}

std::optional<StageAlarm> StageStatus::alarm() const {
  for (const auto& a : axes)
    if (a.alarm_code != 0) return StageAlarm{a.axis, a.alarm_code, {}};
  return std::nullopt;
}

namespace {
std::string hex(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%X", v);
  return buf;
}
}  // namespace

Result<StageStatus> wait_until_settled(Stage& stage, Clock& clock, Nanoseconds timeout,
                                       Nanoseconds period,
                                       const std::function<std::optional<Error>()>& interrupted) {
  const Nanoseconds deadline = clock.now() + timeout;
  for (;;) {
    if (interrupted)
      if (auto e = interrupted()) return fail(std::move(*e));
    auto st = stage.poll();
    if (!st) return fail(st.error());
    if (auto alarm = st->alarm()) {
      return fail(Error{
          ErrorCode::kDevice,
          std::string("alarm ") + hex(alarm->code) + " on axis " + to_string(alarm->axis) +
              (alarm->text.empty() ? "" : " (" + alarm->text + ")") + " while waiting to settle",
          false, stage.name(), std::string("axis ") + to_string(alarm->axis)});
    }
    if (st->settled()) return st;
    if (clock.now() >= deadline) {
      return fail(Error{ErrorCode::kTimeout,
                        "not settled after " + std::to_string(timeout.count() / 1000000) + " ms (" +
                            to_string(st->motion) + ", at " + describe(st->actual, stage.axes()) +
                            ")",
                        true, stage.name(), "wait_until_settled"});
    }
    clock.sleep_for(period);
  }
}

Result<void> validate_target(const std::string& device, const StagePose& target,
                             const std::vector<AxisKind>& axes, const SoftLimits& limits) {
  for (AxisKind a : kAllAxes) {
    const double v = target[a];
    const std::string where = std::string("axis ") + to_string(a);
    if (!std::isfinite(v))
      return fail(Error{ErrorCode::kInvalidArgument,
                        std::string("target ") + to_string(a) + " is not a finite number", false,
                        device, where});
    if (v != 0 && std::find(axes.begin(), axes.end(), a) == axes.end())
      return fail(Error{ErrorCode::kInvalidArgument,
                        std::string("target ") + to_string(a) + " = " + std::to_string(v) +
                            " but this stage has no " + to_string(a) + " axis (must be 0)",
                        false, device, where});
  }
  if (auto bad = limits.first_violation(target, axes))
    return fail(soft_limit_error(device, *bad, target[*bad], *limits.range[*bad]));
  return {};
}

std::optional<StagePose> Stage::home_position() const { return std::nullopt; }

Result<void> Stage::follow(const StageTrajectory& /*path*/) {
  return fail(Error{ErrorCode::kState,
                    "this stage has no contouring mode: it cannot follow a trajectory", false,
                    name(), "follow"});
}

Result<void> validate_trajectory(const std::string& device, const StageTrajectory& path,
                                 const std::vector<AxisKind>& axes, const SoftLimits& limits) {
  auto bad = [&](std::size_t i, const std::string& what) {
    return fail(Error{ErrorCode::kInvalidArgument, "trajectory knot " + std::to_string(i) + ": " + what,
                      false, device, "knot " + std::to_string(i)});
  };
  if (path.knots.size() < 2)
    return fail(Error{ErrorCode::kInvalidArgument,
                      "a trajectory needs at least 2 knots, got " +
                          std::to_string(path.knots.size()),
                      false, device, "trajectory"});
  for (std::size_t i = 0; i < path.knots.size(); ++i) {
    const auto& k = path.knots[i];
    if (!std::isfinite(k.t_s)) return bad(i, "time is not a finite number");
    if (i == 0 && k.t_s != 0) return bad(i, "time " + std::to_string(k.t_s) + " s, expected 0");
    if (i > 0 && !(k.t_s > path.knots[i - 1].t_s))
      return bad(i, "time " + std::to_string(k.t_s) + " s is not after the previous knot's " +
                        std::to_string(path.knots[i - 1].t_s) + " s");
    if (auto r = validate_target(device, k.q, axes, limits); !r) {
      Error e = r.error();
      e.message = "trajectory knot " + std::to_string(i) + ": " + e.message;
      e.where = "knot " + std::to_string(i) + " " + e.where;
      return fail(std::move(e));
    }
    const bool ends = i == 0 || i + 1 == path.knots.size();
    for (AxisKind a : kAllAxes) {
      const double v = k.v[a];
      const bool has = std::find(axes.begin(), axes.end(), a) != axes.end();
      if (!std::isfinite(v) || (v != 0 && (!has || ends)))
        return bad(i, std::string("velocity ") + to_string(a) + " = " + std::to_string(v) + " " +
                          unit_of(a) + "/s, expected " +
                          (ends ? "0 (the path starts and ends at rest)"
                                : has ? "a finite number" : "0 (the stage has no such axis)"));
    }
  }
  return {};
}

Error soft_limit_error(const std::string& device, AxisKind axis, double value,
                       const AxisRange& range) {
  char buf[200];
  std::snprintf(buf, sizeof buf, "target %s = %.6g %s is outside the soft limits [%.6g, %.6g]",
                to_string(axis), value, unit_of(axis), range.min, range.max);
  return Error{ErrorCode::kInvalidArgument, buf, false, device,
               std::string("soft limit ") + to_string(axis)};
}

}  // namespace ypsrig::drivers
