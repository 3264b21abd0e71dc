#include "ypsrig/rig/rig_factory.hpp"

#include <algorithm>
#include <span>
#include <string>

#include "ypsrig/drivers/sim/sim_devices.hpp"
#include "ypsrig/drivers/usb/usb_ccd_array.hpp"
#include "ypsrig/foundation/little_endian.hpp"
#include "ypsrig/rig/config/usb_ccd_config.hpp"
#include "ypsrig/rig/modbus_devices.hpp"

namespace ypsrig::rig {

namespace {

// A kind the section does not take: the loader refuses it, so only a
// description built by hand (or a usb ccd without its mapping) gets here.
[[noreturn]] void unsupported(const std::optional<YamlNode>& device, DriverKind kind,
                              const char* section, const char* supported) {
  const std::string expected =
      std::string("a driver of '") + section + "' (" + supported + ")";
  if (device) device->at("driver").fail(expected);
  throw ConfigError({}, std::string(section) + ".driver", to_string(kind), expected);
}

// The simulated rig's state: the world's snapshot and the clock's reading.
// Token: "YPSR", version (u32), clock ns (i64), world snapshot; little-endian.
class SimRigState final : public drivers::RigStateSnapshots {
 public:
  SimRigState(drivers::sim::SimWorld& world, drivers::SimClock& clock)
      : world_(world), clock_(clock) {}

  Result<std::vector<std::uint8_t>> save_state() override {
    std::vector<std::uint8_t> out;
    little_endian::append(out, kMagic);
    little_endian::append(out, kVersion);
    little_endian::append(out, static_cast<std::uint64_t>(clock_.now().count()));
    const auto w = world_.save_state();
    out.insert(out.end(), w.begin(), w.end());
    return out;
  }

  Result<void> restore_state(std::span<const std::uint8_t> token) override {
    constexpr std::size_t kHeader = 16;
    if (token.size() < kHeader || little_endian::load<std::uint32_t>(token.data()) != kMagic)
      return bad("not a simulated rig's state token");
    if (const auto v = little_endian::load<std::uint32_t>(token.data() + 4); v != kVersion)
      return bad("token version " + std::to_string(v) + ", this build reads version " +
                 std::to_string(kVersion));
    const auto saved =
        static_cast<std::int64_t>(little_endian::load<std::uint64_t>(token.data() + 8));
    // The world's snapshot is checked before the clock moves.
    const auto world = token.subspan(kHeader);
    if (auto r = world_.restore_state(world); !r) return r;
    // Time is part of the simulated rig: a fresh process is behind the run
    // it resumes. Advance, then restore again so the world's times are
    // exactly as saved (restoring is idempotent).
    if (const auto now = clock_.now().count(); now < saved) {
      clock_.advance(drivers::Nanoseconds(saved - now));
      return world_.restore_state(world);
    }
    return {};
  }

 private:
  static constexpr std::uint32_t kMagic = 0x52535059;  // "YPSR"
  static constexpr std::uint32_t kVersion = 1;

  static Result<void> bad(const std::string& why) {
    return fail(Error{ErrorCode::kInvalidArgument, "sim rig state: " + why, false, "sim rig",
                      "restore_state"});
  }

  drivers::sim::SimWorld& world_;
  drivers::SimClock& clock_;
};

}  // namespace

RigDevices build_rig(const RigDescription& rig, const RigFactoryOptions& options) {
  RigDevices d;
  if (rig.any_sim()) {
    // A real driver (e.g. a Modbus stage in front of `ypsrig sim serve`) waits
    // and times out in real time: never let a shared simulated clock run faster.
    const bool real_driver =
        rig.stage.kind != DriverKind::kSim || rig.leds.kind != DriverKind::kSim ||
        rig.ccd.kind != DriverKind::kSim;
    const double scale =
        real_driver ? std::max(options.sim_clock_scale, 1.0) : options.sim_clock_scale;
    auto sim_clock = std::make_unique<drivers::SimClock>(scale);
    d.world = std::make_unique<drivers::sim::SimWorld>(sim_world_config(rig), *sim_clock);
    // Only when the world is the whole rig: a real driver has state of its own.
    if (!real_driver) d.state = std::make_unique<SimRigState>(*d.world, *sim_clock);
    d.clock = std::move(sim_clock);
  } else {
    d.clock = std::make_unique<drivers::SteadyClock>();
  }
  switch (rig.stage.kind) {
    case DriverKind::kSim:
      d.stage = std::make_unique<drivers::sim::SimStage>(*d.world);
      break;
    case DriverKind::kModbus:
      d.stage = build_modbus_stage(rig.stage, *d.clock);
      break;
    case DriverKind::kUsb:
      unsupported(rig.stage.node, rig.stage.kind, "stage", "'modbus' or 'sim'");
  }
  switch (rig.leds.kind) {
    case DriverKind::kSim:
      d.leds = std::make_unique<drivers::sim::SimLedBank>(*d.world);
      break;
    case DriverKind::kModbus:
      d.leds = build_modbus_leds(rig.leds);
      break;
    case DriverKind::kUsb:
      unsupported(rig.leds.node, rig.leds.kind, "leds", "'modbus' or 'sim'");
  }
  switch (rig.ccd.kind) {
    case DriverKind::kSim:
      d.ccd = std::make_unique<drivers::sim::SimCcdArray>(*d.world);
      break;
    case DriverKind::kUsb:
      if (!rig.ccd.node) unsupported(rig.ccd.node, rig.ccd.kind, "ccd", "'usb' needs its mapping");
      d.ccd = std::make_unique<drivers::UsbCcdArray>(parse_usb_ccd(*rig.ccd.node, rig.sensor),
                                                     *d.clock);
      break;
    case DriverKind::kModbus:
      unsupported(rig.ccd.node, rig.ccd.kind, "ccd", "'sim' or 'usb'");
  }
  return d;
}

solver::StageMotion stage_motion(const RigDescription& rig) {
  if (rig.stage.kind == DriverKind::kModbus) return modbus_stage_motion(modbus_stage_config(rig.stage));
  solver::StageMotion m;
  if (!rig.stage.sim) return m;
  m.axes.resize(
      static_cast<std::size_t>(drivers::kAxisKindCount));  // absent axes never travel: no time
  for (drivers::AxisKind a : rig.stage.axes) {
    const auto& d = rig.stage.sim->dynamics[a];
    auto& out = m.axes[static_cast<std::size_t>(drivers::index_of(a))];
    out.max_velocity = d.max_velocity;
    out.max_acceleration = d.max_acceleration;
    out.settle_s = std::chrono::duration<double>(d.settle_time).count();
    out.ringing_amplitude = d.ringing_amplitude;
    out.ringing_reference = d.ringing_reference;
    out.ringing_decay_s = std::chrono::duration<double>(d.ringing_decay).count();
    out.in_position_window = d.in_position_window;
  }
  return m;
}

drivers::Nanoseconds line_set_readout(const RigDescription& rig, const RigDevices& devices) {
  return rig.ccd.kind == DriverKind::kSim && devices.world ? devices.world->readout_time()
                                                  : drivers::Nanoseconds{0};
}

}  // namespace ypsrig::rig
