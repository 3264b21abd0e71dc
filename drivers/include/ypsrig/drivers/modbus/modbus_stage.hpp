// ModbusStage — a Stage (stage.hpp) driven over Modbus through a RegisterMap:
// any drive whose dialect a map file describes, 1 to 6 axes, either one unit
// id per axis or one controller with several axes (AxisAddressing).
//
// Units: positions in mm (x, y, z) and rad (yaw, pitch, roll) at this
// interface; the map's fields are in mm and DEGREES (rad are converted here).
// Register words never leave this class.
//
// Motion: move_to()/home() check the state, the soft limits and the alarm
// first (a refused move writes nothing), then run the map's step list on
// every axis. poll() applies the completion rule per axis: the `started`
// condition (the busy/acknowledge edge) must be seen after the trigger before
// `done` counts, so an in-position bit left over from the last move never ends
// the next one at once. No edge within start_timeout, or no `done` within
// done_timeout + travel / speed (a stall), sends the stop command and returns
// kTimeout. If the link had to reconnect during a move (the drive or the
// network restarted), the move is re-issued once; a second loss is an error.
// On `done`, the position must be within the map's tolerance of the target,
// or poll() reports kDevice.
//
// A request that times out or gets a mismatched reply is resynchronised and
// re-sent by the link (LinkConfig::retries) before poll() or a command reports
// kTimeout. Re-sending is safe because every map writes absolute values: a
// re-sent trigger repeats the same move to the same target. Recovered faults
// are kept for the run's log (take_recovered_faults()).
// Errors: as Stage; transport errors come from ModbusLink with unit, function,
// address and libmodbus's message in Error::where / message.
// Time: waits (pulse widths, wait/sleep steps) run on the injected Clock.
// Thread-compatible (one thread at a time), as every Device.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ypsrig/drivers/clock.hpp"
#include "ypsrig/drivers/modbus/modbus_link.hpp"
#include "ypsrig/drivers/modbus/register_map.hpp"
#include "ypsrig/drivers/stage.hpp"

namespace ypsrig::drivers::modbus {

struct ModbusStageConfig {
  RegisterMap map;
  LinkConfig link;             // endpoint, timeouts, limits (see link_config_for)
  std::vector<AxisKind> axes;  // kinematic order, 1..map.max_axes
  std::vector<int> units;      // unit id per axis; empty: map.transport.unit + i (or unit for all)
  SoftLimits soft_limits;      // mm / rad; every axis must have a range
  StagePose home;              // mm / rad: where the drives' homing ends (their home offset)
  std::string name = "modbus stage";
};

// A LinkConfig from the map's transport defaults and an endpoint.
LinkConfig link_config_for(const RegisterMap& map, std::variant<TcpEndpoint, RtuEndpoint> endpoint,
                           std::string device);

class ModbusStage final : public Stage {
 public:
  // No I/O. Throws std::invalid_argument on an inconsistent config (a loader
  // or programming error: no axes, too many, axis without soft limits).
  ModbusStage(ModbusStageConfig config, Clock& clock);
  ~ModbusStage() override;

  std::string name() const override { return config_.name; }

  const std::vector<AxisKind>& axes() const override { return config_.axes; }
  const SoftLimits& soft_limits() const override { return config_.soft_limits; }
  Result<StageStatus> poll() override;
  Result<void> home() override;
  std::optional<StagePose> home_position() const override { return config_.home; }
  Result<void> move_to(const StagePose& target) override;
  Result<void> stop() override;
  Result<void> quick_stop() override;
  Result<void> reset_alarm() override;
  std::vector<std::string> take_recovered_faults() override { return link_.take_recovered(); }

  // The link, for statistics (reconnects, timeouts) in tests and benchmarks.
  const ModbusLink& link() const { return link_; }

 private:
  Result<void> on_configure() override;
  Result<void> on_activate() override;
  Result<void> on_deactivate() override;
  Result<void> on_cleanup() override;
  enum class Phase { kIdle, kAwaitStart, kRunning };
  struct AxisRun {
    Phase phase = Phase::kIdle;
    bool homing = false;
    bool homed = false;  // tracked here when the map has no `homed` bit
    double target = 0;   // map units (mm or deg)
    Nanoseconds trigger_time{0};
    Nanoseconds deadline{0};
    bool resumed = false;
  };
  struct Snapshot;  // decoded registers of one axis

  Result<void> require(LifecycleState s, const char* call) const;
  Result<void> run_steps(const StepList& steps, int axis, double target);
  Result<Snapshot> read_axis(int axis);
  Result<void> stop_all();
  bool eval(const Condition& c, const Snapshot& s) const;
  int unit_of_axis(int axis) const;
  double to_map(int axis, double v) const;    // mm/rad -> mm/deg
  double from_map(int axis, double v) const;  // mm/deg -> mm/rad

  ModbusStageConfig config_;
  Clock& clock_;
  ModbusLink link_;
  std::vector<AxisRun> runs_;
  std::uint64_t reconnects_seen_ = 0;
  int homed_bit_ = -1;
};

}  // namespace ypsrig::drivers::modbus
