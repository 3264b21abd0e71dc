// SimStage, SimLedBank, SimCcdArray — ordinary implementations of the
// hardware interfaces, standing in front of one shared SimWorld.
//
// They behave like the real devices: lifecycle and errors as in the interface
// headers, soft limits checked by the stage, a timeout costs the caller the
// timeout on the world's clock, a capture waits integration + readout. The
// world must outlive them. Each device object is thread-compatible; several
// devices on one world may live in different threads (the world is
// thread-safe).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ypsrig/drivers/led_bank.hpp"
#include "ypsrig/drivers/linear_ccd_array.hpp"
#include "ypsrig/drivers/sim/sim_world.hpp"
#include "ypsrig/drivers/stage.hpp"

namespace ypsrig::drivers::sim {

// How long a device that does not answer makes the caller wait.
inline constexpr Nanoseconds kSimDeviceTimeout = std::chrono::milliseconds(200);

class SimStage final : public Stage {
 public:
  explicit SimStage(SimWorld& world);
  std::string name() const override { return "sim stage"; }

  const std::vector<AxisKind>& axes() const override;
  const SoftLimits& soft_limits() const override;
  Result<StageStatus> poll() override;
  Result<void> home() override;
  // The world's home (SimStageSpec::home).
  std::optional<StagePose> home_position() const override;
  Result<void> move_to(const StagePose& target) override;
  // The simulated drives' contouring mode (SimWorld::stage_follow).
  Result<void> follow(const StageTrajectory& path) override;
  Result<void> stop() override;
  Result<void> quick_stop() override;
  Result<void> reset_alarm() override;

 private:
  Result<void> on_configure() override;
  Result<void> on_activate() override;
  Result<void> on_deactivate() override;
  Result<void> on_cleanup() override;
  Result<void> require(LifecycleState s, const char* call) const;
  Result<void> answer();  // kTimeout (after waiting) when the world says the stage is silent
  // The checks of move_to and follow, in order: active, the target's own
  // check (`valid`), the stage answers, homed.
  Result<void> ready_to_move(const char* call, const Result<void>& valid);

  SimWorld& world_;
};

class SimLedBank final : public LedBank {
 public:
  explicit SimLedBank(SimWorld& world);
  std::string name() const override { return "sim leds"; }

  std::size_t size() const override { return names_.size(); }
  const std::vector<std::string>& led_names() const override { return names_; }
  Result<void> set_only(std::size_t index) override;
  Result<void> all_off() override;
  Result<std::vector<bool>> read_states() override;

 private:
  Result<void> on_configure() override;
  Result<void> on_activate() override;
  Result<void> on_deactivate() override;
  Result<void> on_cleanup() override;
  Result<void> answer();

  SimWorld& world_;
  std::vector<std::string> names_;
};

class SimCcdArray final : public LinearCcdArray {
 public:
  explicit SimCcdArray(SimWorld& world);
  // A capture still begun is finished (its render collected: the world
  // renders one set at a time).
  ~SimCcdArray() override;
  std::string name() const override { return "sim ccd"; }

  std::size_t unit_count() const override;
  const solver::CcdGeometry& geometry() const override;
  IntegrationLimits integration_limits() const override { return {}; }
  std::uint16_t full_scale() const override;
  Result<void> set_integration_time(Microseconds t) override;
  Microseconds integration_time() const override { return integration_; }
  // begin_capture() + finish_capture(): the lines render on the world's
  // pool from the end of the integration while the caller computes.
  Result<LineSet> capture(Nanoseconds timeout) override;

 private:
  Result<void> on_begin_capture(Nanoseconds timeout) override;
  Result<LineSet> on_finish_capture(Nanoseconds timeout) override;
  Result<void> expose(Nanoseconds start, Nanoseconds timeout);
  Result<void> on_configure() override { return {}; }
  Result<void> on_activate() override { return {}; }
  Result<void> on_deactivate() override { return {}; }
  Result<void> on_cleanup() override { return {}; }

  SimWorld& world_;
  Microseconds integration_{std::chrono::milliseconds(5)};
  std::uint64_t sequence_ = 0;  // the board's counter (lost sets consume numbers)
  std::uint64_t last_delivered_ = 0;
  bool delivered_any_ = false;
  Nanoseconds begun_at_{0};             // the capture begun: when, and the end of its
  Nanoseconds end_of_integration_{0};  // integration (its lines are rendering)
};

}  // namespace ypsrig::drivers::sim
