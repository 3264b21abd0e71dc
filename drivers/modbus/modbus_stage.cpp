#include "ypsrig/drivers/modbus/modbus_stage.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace ypsrig::drivers::modbus {

namespace {

std::string axis_where(AxisKind a, int unit) {
  return fmt::format("axis {} (unit {})", to_string(a), unit);
}

}  // namespace

LinkConfig link_config_for(const RegisterMap& map, std::variant<TcpEndpoint, RtuEndpoint> endpoint,
                           std::string device) {
  LinkConfig c;
  c.endpoint = std::move(endpoint);
  c.response_timeout = map.transport.response_timeout;
  c.byte_timeout = map.transport.byte_timeout;
  c.limits = map.transport.limits;
  c.reconnect = map.transport.reconnect;
  c.device = std::move(device);
  return c;
}

// Decoded registers of one axis: position (map units) and the status words.
struct ModbusStage::Snapshot {
  double position = 0;
  std::uint32_t alarm_code = 0;
  std::vector<std::uint16_t> status;  // indexed by field index (only status fields filled)
};

ModbusStage::ModbusStage(ModbusStageConfig config, Clock& clock)
    : config_(std::move(config)), clock_(clock), link_(config_.link) {
  if (config_.axes.empty() || static_cast<int>(config_.axes.size()) > config_.map.max_axes)
    throw std::invalid_argument(
        fmt::format("{}: 1 to {} axes expected", config_.name, config_.map.max_axes));
  for (std::size_t i = 1; i < config_.axes.size(); ++i)
    if (index_of(config_.axes[i - 1]) >= index_of(config_.axes[i]))
      throw std::invalid_argument(config_.name + ": axes must be in kinematic order");
  for (AxisKind a : config_.axes)
    if (!config_.soft_limits.range[a])
      throw std::invalid_argument(config_.name + ": no soft limits for axis " + to_string(a));
  if (!config_.units.empty() && config_.units.size() != config_.axes.size())
    throw std::invalid_argument(config_.name + ": one unit id per axis expected");
  if (const std::string bad = config_.map.validate(); !bad.empty())
    throw std::invalid_argument(config_.name + ": register map: expected " + bad);
  runs_.resize(config_.axes.size());
  if (auto b = config_.map.bit_index(bit_role::kHomed)) homed_bit_ = *b;
}

ModbusStage::~ModbusStage() = default;

int ModbusStage::unit_of_axis(int axis) const {
  if (!config_.units.empty()) return config_.units[static_cast<std::size_t>(axis)];
  return config_.map.addressing == AxisAddressing::kStride ? config_.map.transport.unit
                                                           : config_.map.transport.unit + axis;
}

double ModbusStage::to_map(int axis, double v) const {
  return is_prismatic(config_.axes[static_cast<std::size_t>(axis)]) ? v : v * kDegPerRad;
}
double ModbusStage::from_map(int axis, double v) const {
  return is_prismatic(config_.axes[static_cast<std::size_t>(axis)]) ? v : v / kDegPerRad;
}

Result<void> ModbusStage::require(LifecycleState s, const char* call) const {
  if (state() == s) return {};
  return fail(state_error(config_.name, call, state(), to_string(s)));
}

Result<void> ModbusStage::on_configure() {
  if (auto r = link_.connect(); !r) return r;
  for (int i = 0; i < static_cast<int>(runs_.size()); ++i) {
    if (auto s = read_axis(i); !s) {
      link_.close();
      return fail(s.error());
    }
  }
  for (auto& r : runs_) r = AxisRun{};
  reconnects_seen_ = link_.stats().reconnects;
  return {};
}

Result<void> ModbusStage::on_activate() {
  for (int i = 0; i < static_cast<int>(runs_.size()); ++i)
    if (auto r = run_steps(config_.map.enable, i, 0.0); !r) return r;
  return {};
}

Result<void> ModbusStage::on_deactivate() {
  return stop_all();
}

Result<void> ModbusStage::on_cleanup() {
  link_.close();
  return {};
}

Result<void> ModbusStage::run_steps(const StepList& steps, int axis, double target) {
  const RegisterMap& map = config_.map;
  const int unit = unit_of_axis(axis);
  const auto value_of = [&](const FieldWrite& w) {
    switch (w.source) {
      case ValueSource::kConstant:
        return w.constant;
      case ValueSource::kTarget:
        return target;
      case ValueSource::kSpeed:
        return map.motion.speed;
      case ValueSource::kAccel:
        return map.motion.accel;
      case ValueSource::kDecel:
        return map.motion.decel;
      case ValueSource::kAxisNumber:
        return static_cast<double>(axis);
    }
    return 0.0;
  };
  const auto encode = [&](const FieldWrite& w, std::vector<std::uint16_t>& words,
                          std::vector<bool>& bits) -> Result<void> {
    const FieldSpec& f = map.fields[static_cast<std::size_t>(w.field)];
    const double v = value_of(w);
    if (is_bit_table(f.table)) {
      bits.push_back(v != 0);
      return {};
    }
    std::array<std::uint16_t, 2> enc{};
    int n = 0;
    if (!encode_raw(f.type, v / f.scale, f.format, enc, n))
      return fail(Error{ErrorCode::kInvalidArgument,
                        fmt::format("{} = {} does not fit the field ({} × {})", f.name, v,
                                    to_string(f.type), f.scale),
                        false, config_.name, axis_where(config_.axes[axis], unit)});
    words.insert(words.end(), enc.begin(), enc.begin() + n);
    return {};
  };
  for (const Step& s : steps) {
    switch (s.kind) {
      case StepKind::kWrite:
      case StepKind::kBlockWrite: {
        std::vector<std::uint16_t> words;
        std::vector<bool> bits;
        for (const auto& w : s.writes)
          if (auto r = encode(w, words, bits); !r) return r;
        const int addr = map.address_of(s.writes.front().field, axis);
        auto r = bits.empty() ? link_.write_registers(unit, addr, words)
                              : link_.write_bits(unit, addr, bits);
        if (!r) return r;
        break;
      }
      case StepKind::kPulse: {
        const BitSpec& b = map.bits[static_cast<std::size_t>(s.bit)];
        const FieldSpec& f = map.fields[static_cast<std::size_t>(b.field)];
        const int addr = map.address_of(b.field, axis);
        auto cur = link_.read_registers(f.table, unit, addr, 1);
        if (!cur) return fail(cur.error());
        const std::uint16_t mask = static_cast<std::uint16_t>(1u << b.bit);
        const std::uint16_t word = decode_u16((*cur)[0], f.format);
        const std::uint16_t on = encode_u16(static_cast<std::uint16_t>(word | mask), f.format);
        const std::uint16_t off = encode_u16(static_cast<std::uint16_t>(word & ~mask), f.format);
        if (auto r = link_.write_registers(unit, addr, std::span(&on, 1)); !r) return r;
        clock_.sleep_for(s.duration);
        if (auto r = link_.write_registers(unit, addr, std::span(&off, 1)); !r) return r;
        break;
      }
      case StepKind::kWaitUntil: {
        const Nanoseconds deadline = clock_.now() + s.duration;
        for (;;) {
          auto snap = read_axis(axis);
          if (!snap) return fail(snap.error());
          if (eval(s.until, *snap)) break;
          if (clock_.now() >= deadline)
            return fail(Error{ErrorCode::kTimeout,
                              fmt::format("a wait step did not see its condition within {} ms",
                                          s.duration.count()),
                              true, config_.name, axis_where(config_.axes[axis], unit)});
          clock_.sleep_for(map.motion.poll_interval);
        }
        break;
      }
      case StepKind::kSleep:
        clock_.sleep_for(s.duration);
        break;
    }
  }
  return {};
}

Result<ModbusStage::Snapshot> ModbusStage::read_axis(int axis) {
  const RegisterMap& map = config_.map;
  const int unit = unit_of_axis(axis);
  // One read per run of nearby fields of the same table (fewer round trips).
  struct Want {
    int field;
    Table table;
    int addr;
    int count;
  };
  std::vector<Want> want;
  const auto add = [&](int f) {
    if (f < 0) return;
    const FieldSpec& s = map.fields[static_cast<std::size_t>(f)];
    want.push_back({f, s.table, map.address_of(f, axis), register_count(s.type)});
  };
  add(map.position_field);
  add(map.alarm_code_field);
  for (int f : map.status_fields) add(f);
  std::sort(want.begin(), want.end(), [](const Want& a, const Want& b) {
    return a.table != b.table ? a.table < b.table : a.addr < b.addr;
  });
  Snapshot snap;
  snap.status.assign(map.fields.size(), 0);
  constexpr int kMaxGap = 8;  // registers read in vain to save a round trip
  std::size_t i = 0;
  while (i < want.size()) {
    std::size_t j = i + 1;
    int end = want[i].addr + want[i].count;
    while (j < want.size() && want[j].table == want[i].table && want[j].addr <= end + kMaxGap &&
           std::max(end, want[j].addr + want[j].count) - want[i].addr <=
               map.transport.limits.max_read_registers) {
      end = std::max(end, want[j].addr + want[j].count);
      ++j;
    }
    auto words = link_.read_registers(want[i].table, unit, want[i].addr, end - want[i].addr);
    // A late reply was already resynchronised and retried by the link.
    if (!words) return fail(words.error());
    for (std::size_t k = i; k < j; ++k) {
      const Want& w = want[k];
      const FieldSpec& f = map.fields[static_cast<std::size_t>(w.field)];
      const std::span<const std::uint16_t> span(words->data() + (w.addr - want[i].addr),
                                                static_cast<std::size_t>(w.count));
      const double raw = decode_raw(f.type, span, f.format);
      if (w.field == map.position_field) snap.position = raw * f.scale;
      if (w.field == map.alarm_code_field) snap.alarm_code = static_cast<std::uint32_t>(raw);
      if (f.type == FieldType::kU16)
        snap.status[static_cast<std::size_t>(w.field)] = static_cast<std::uint16_t>(raw);
    }
    i = j;
  }
  return snap;
}

bool ModbusStage::eval(const Condition& c, const Snapshot& s) const {
  if (c.empty()) return false;
  for (const auto& t : c.terms) {
    const BitSpec& b = config_.map.bits[static_cast<std::size_t>(t.bit)];
    const bool v = (s.status[static_cast<std::size_t>(b.field)] >> b.bit) & 1u;
    if (c.any && v == t.state) return true;
    if (!c.any && v != t.state) return false;
  }
  return !c.any;
}

Result<StageStatus> ModbusStage::poll() {
  if (state() == LifecycleState::kUnconfigured)
    return fail(state_error(config_.name, "poll", state(), "configured or active"));
  const RegisterMap& map = config_.map;
  StageStatus st;
  bool any_alarm = false, any_homing = false, any_moving = false;
  for (int i = 0; i < static_cast<int>(runs_.size()); ++i) {
    AxisRun& run = runs_[static_cast<std::size_t>(i)];
    const AxisKind kind = config_.axes[static_cast<std::size_t>(i)];
    auto snap = read_axis(i);
    if (!snap) return fail(snap.error());
    // A reconnect during a move: the drive may have lost it. Re-issue once.
    const std::uint64_t reconnects = link_.stats().reconnects;
    if (reconnects != reconnects_seen_) {
      reconnects_seen_ = reconnects;
      for (int k = 0; k < static_cast<int>(runs_.size()); ++k) {
        AxisRun& rk = runs_[static_cast<std::size_t>(k)];
        if (rk.phase == Phase::kIdle) continue;
        if (rk.resumed)
          return fail(Error{ErrorCode::kDisconnected,
                            "the link was lost twice during one move; giving up", false,
                            config_.name, axis_where(config_.axes[k], unit_of_axis(k))});
        rk.resumed = true;
        if (auto r = run_steps(rk.homing ? map.home : map.move, k, rk.target); !r)
          return fail(r.error());
        rk.phase = Phase::kAwaitStart;
        rk.trigger_time = clock_.now();
      }
      snap = read_axis(i);
      if (!snap) return fail(snap.error());
    }
    const bool fault = eval(map.completion.fault, *snap);
    const bool started = eval(map.completion.started, *snap);
    const bool done = eval(map.completion.done, *snap);
    const Nanoseconds now = clock_.now();
    if (fault) {
      run.phase = Phase::kIdle;
    } else if (run.phase == Phase::kAwaitStart) {
      if (started) {
        run.phase = Phase::kRunning;
      } else if (now - run.trigger_time > map.completion.start_timeout) {
        run.phase = Phase::kIdle;
        (void)stop_all();
        return fail(Error{ErrorCode::kTimeout,
                          fmt::format("no busy/acknowledge edge within {} ms of the trigger",
                                      map.completion.start_timeout.count()),
                          true, config_.name, axis_where(kind, unit_of_axis(i))});
      }
    }
    if (!fault && run.phase == Phase::kRunning) {
      if (done && !started) {
        run.phase = Phase::kIdle;
        if (run.homing) run.homed = true;
        const double tol = map.motion.tolerance;
        if (!run.homing && std::fabs(snap->position - run.target) > tol)
          return fail(Error{ErrorCode::kDevice,
                            fmt::format("the drive reports in position at {:.4f}, target {:.4f} "
                                        "(tolerance {})",
                                        snap->position, run.target, tol),
                            false, config_.name, axis_where(kind, unit_of_axis(i))});
        run.homing = false;
      } else if (now > run.deadline) {
        run.phase = Phase::kIdle;
        (void)stop_all();
        return fail(Error{ErrorCode::kTimeout,
                          "the axis did not reach its target in time (stall?); stop sent", true,
                          config_.name, axis_where(kind, unit_of_axis(i))});
      }
    }
    AxisStatus ax;
    ax.axis = kind;
    ax.position = from_map(i, snap->position);
    ax.homed = homed_bit_ >= 0 ? eval(Condition{{{homed_bit_, true}}, false}, *snap) : run.homed;
    ax.moving = run.phase != Phase::kIdle || started;
    ax.in_position = run.phase == Phase::kIdle && done && !fault;
    ax.alarm_code = fault ? std::max<std::uint32_t>(snap->alarm_code, 1u) : 0u;
    any_alarm = any_alarm || fault;
    any_homing = any_homing || (run.phase != Phase::kIdle && run.homing);
    any_moving = any_moving || ax.moving;
    st.actual[kind] = ax.position;
    st.axes.push_back(ax);
  }
  st.motion = any_alarm    ? MotionState::kAlarm
              : any_homing ? MotionState::kHoming
              : any_moving ? MotionState::kMoving
                           : MotionState::kIdle;
  return st;
}

Result<void> ModbusStage::home() {
  if (auto r = require(LifecycleState::kActive, "home"); !r) return r;
  for (const auto& run : runs_)
    if (run.phase != Phase::kIdle)
      return fail(Error{ErrorCode::kState, "a move or homing is still running", false, config_.name,
                        "home"});
  auto st = poll();
  if (!st) return fail(st.error());
  if (auto a = st->alarm())
    return fail(Error{ErrorCode::kDevice, fmt::format("alarm 0x{:X} is active", a->code), false,
                      config_.name, std::string("axis ") + to_string(a->axis)});
  for (int i = 0; i < static_cast<int>(runs_.size()); ++i) {
    AxisRun& run = runs_[static_cast<std::size_t>(i)];
    if (auto r = run_steps(config_.map.home, i, 0.0); !r) return r;
    run.phase = Phase::kAwaitStart;
    run.homing = true;
    run.resumed = false;
    run.target = 0;
    run.trigger_time = clock_.now();
    run.deadline = run.trigger_time + config_.map.completion.done_timeout;
  }
  return {};
}

Result<void> ModbusStage::move_to(const StagePose& target) {
  if (auto r = require(LifecycleState::kActive, "move_to"); !r) return r;
  if (auto v = validate_target(config_.name, target, config_.axes, config_.soft_limits); !v)
    return v;
  for (const auto& run : runs_)
    if (run.phase != Phase::kIdle)
      return fail(Error{ErrorCode::kState, "a move or homing is still running", false, config_.name,
                        "move_to"});
  auto st = poll();
  if (!st) return fail(st.error());
  if (auto a = st->alarm())
    return fail(Error{ErrorCode::kDevice, fmt::format("alarm 0x{:X} is active", a->code), false,
                      config_.name, std::string("axis ") + to_string(a->axis)});
  if (!st->homed())
    return fail(Error{ErrorCode::kState, "the stage is not homed", false, config_.name, "move_to"});
  for (int i = 0; i < static_cast<int>(runs_.size()); ++i) {
    AxisRun& run = runs_[static_cast<std::size_t>(i)];
    const AxisKind kind = config_.axes[static_cast<std::size_t>(i)];
    const double t = to_map(i, target[kind]);
    const double from = to_map(i, st->actual[kind]);
    if (auto r = run_steps(config_.map.move, i, t); !r) return r;
    run.phase = Phase::kAwaitStart;
    run.homing = false;
    run.resumed = false;
    run.target = t;
    run.trigger_time = clock_.now();
    run.deadline = run.trigger_time + config_.map.completion.done_timeout +
                   std::chrono::duration_cast<Nanoseconds>(std::chrono::duration<double>(
                       2.0 * std::fabs(t - from) / config_.map.motion.speed));
  }
  return {};
}

Result<void> ModbusStage::stop_all() {
  Result<void> first;
  for (int i = 0; i < static_cast<int>(runs_.size()); ++i) {
    runs_[static_cast<std::size_t>(i)].phase = Phase::kIdle;
    runs_[static_cast<std::size_t>(i)].homing = false;
    if (auto r = run_steps(config_.map.stop, i, 0.0); !r && first) first = r;
  }
  return first;
}

Result<void> ModbusStage::stop() {
  if (auto r = require(LifecycleState::kActive, "stop"); !r) return r;
  return stop_all();
}

Result<void> ModbusStage::quick_stop() {
  if (state() == LifecycleState::kUnconfigured)
    return fail(state_error(config_.name, "quick_stop", state(), "configured or active"));
  return stop_all();  // the maps have one stop; drives decelerate at their stop rate
}

Result<void> ModbusStage::reset_alarm() {
  if (auto r = require(LifecycleState::kActive, "reset_alarm"); !r) return r;
  for (int i = 0; i < static_cast<int>(runs_.size()); ++i)
    if (auto r = run_steps(config_.map.reset_alarm, i, 0.0); !r) return r;
  auto st = poll();
  if (!st) return fail(st.error());
  if (auto a = st->alarm())
    return fail(Error{ErrorCode::kDevice, fmt::format("alarm 0x{:X} remains after reset", a->code),
                      false, config_.name, std::string("axis ") + to_string(a->axis)});
  return {};
}

}  // namespace ypsrig::drivers::modbus
