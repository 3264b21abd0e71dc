// Device's transitions (device.hpp): the state checks and THE failure rule,
// on a device whose on_* calls fail on demand; and validate_target (stage.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ypsrig/drivers/device.hpp"
#include "ypsrig/drivers/stage.hpp"

namespace ypsrig::drivers {
namespace {

using S = LifecycleState;
constexpr double kInf = std::numeric_limits<double>::infinity();

class ScriptedDevice final : public Device {
 public:
  std::string name() const override { return "scripted"; }
  bool fail_next = false;  // the next on_* call fails (once)
  int calls = 0;           // on_* calls made

 private:
  Result<void> step() {
    ++calls;
    if (!fail_next) return {};
    fail_next = false;
    return fail(Error{ErrorCode::kTimeout, "injected", true, name(), "step"});
  }
  Result<void> on_configure() override { return step(); }
  Result<void> on_activate() override { return step(); }
  Result<void> on_deactivate() override { return step(); }
  Result<void> on_cleanup() override { return step(); }
};

TEST(DeviceLifecycle, WrongStateCallsAreRefusedWithoutCallingTheDevice) {
  ScriptedDevice d;
  using Call = Result<void> (Device::*)();
  for (Call call : {&Device::activate, &Device::deactivate, &Device::cleanup}) {
    auto r = (d.*call)();
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::kState) << r.error().describe();
    EXPECT_EQ(r.error().device, "scripted");
  }
  EXPECT_EQ(d.state(), S::kUnconfigured);
  EXPECT_EQ(d.calls, 0) << "a refused call reached on_*";
  ASSERT_TRUE(d.configure());
  ASSERT_TRUE(d.activate());
  auto r = d.cleanup();
  ASSERT_FALSE(r) << "cleanup from active";
  EXPECT_EQ(r.error().message, "cleanup needs the device configured, it is active");
  EXPECT_EQ(d.state(), S::kActive);
  EXPECT_EQ(d.calls, 2);
}

TEST(DeviceLifecycle, FailedConfigureStaysUnconfigured) {
  ScriptedDevice d;
  d.fail_next = true;
  auto r = d.configure();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout) << "the device's own error comes back";
  EXPECT_EQ(d.state(), S::kUnconfigured);
  EXPECT_TRUE(d.configure()) << "a failed configure can be retried";
}

TEST(DeviceLifecycle, FailedActivateStaysConfigured) {
  ScriptedDevice d;
  ASSERT_TRUE(d.configure());
  d.fail_next = true;
  ASSERT_FALSE(d.activate());
  EXPECT_EQ(d.state(), S::kConfigured);
}

TEST(DeviceLifecycle, FailedDeactivateStillEndsConfigured) {
  ScriptedDevice d;
  ASSERT_TRUE(d.configure());
  ASSERT_TRUE(d.activate());
  d.fail_next = true;
  auto r = d.deactivate();
  ASSERT_FALSE(r) << "the failure is returned";
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout);
  EXPECT_EQ(d.state(), S::kConfigured) << "no commands after a deactivate, failed or not";
  EXPECT_TRUE(d.cleanup());
  EXPECT_EQ(d.state(), S::kUnconfigured);
}

TEST(DeviceLifecycle, FailedCleanupStaysConfigured) {
  ScriptedDevice d;
  ASSERT_TRUE(d.configure());
  d.fail_next = true;
  ASSERT_FALSE(d.cleanup());
  EXPECT_EQ(d.state(), S::kConfigured);
}

// ------------------------------------------------------------ validate_target

SoftLimits xz_limits() {
  SoftLimits l;
  l.range[AxisKind::kX] = AxisRange{-100, 100};
  l.range[AxisKind::kZ] = AxisRange{0, 50};
  return l;
}

TEST(ValidateTarget, AcceptsATargetInsideTheLimits) {
  const std::vector<AxisKind> axes{AxisKind::kX, AxisKind::kZ};
  StagePose t;
  t[AxisKind::kX] = 10;
  t[AxisKind::kZ] = 50;
  EXPECT_TRUE(validate_target("s", t, axes, xz_limits()));
}

TEST(ValidateTarget, RefusesANonFiniteValueOnAnyAxisPresentOrNot) {
  const std::vector<AxisKind> axes{AxisKind::kX, AxisKind::kZ};
  for (AxisKind a : kAllAxes) {
    for (double bad : {std::nan(""), kInf, -kInf}) {
      StagePose t;
      t[a] = bad;
      auto r = validate_target("s", t, axes, xz_limits());
      ASSERT_FALSE(r) << to_string(a) << " = " << bad;
      EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
      EXPECT_EQ(r.error().where, std::string("axis ") + to_string(a));
      EXPECT_NE(r.error().message.find("not a finite number"), std::string::npos)
          << r.error().message;
    }
  }
}

TEST(ValidateTarget, RefusesANonZeroValueOnAnAbsentAxis) {
  const std::vector<AxisKind> axes{AxisKind::kX, AxisKind::kZ};
  StagePose t;
  t[AxisKind::kY] = 1;
  auto r = validate_target("s", t, axes, xz_limits());
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(r.error().where, "axis y");
}

TEST(ValidateTarget, RefusesAValueOutsideTheSoftLimits) {
  const std::vector<AxisKind> axes{AxisKind::kX, AxisKind::kZ};
  StagePose t;
  t[AxisKind::kZ] = 50.001;
  auto r = validate_target("s", t, axes, xz_limits());
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(r.error().where, "soft limit z");
}

}  // namespace
}  // namespace ypsrig::drivers
