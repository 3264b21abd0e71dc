#include "ypsrig/drivers/sim/modbus_sim_server.hpp"

#include <arpa/inet.h>
#include <modbus/modbus.h>
#include <netinet/in.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "ypsrig/drivers/modbus/codec.hpp"

namespace ypsrig::drivers::sim {

namespace mb = drivers::modbus;
using std::chrono::milliseconds;

const char* to_string(ServerEvent::Kind kind) {
  switch (kind) {
    case ServerEvent::Kind::kMove:
      return "move";
    case ServerEvent::Kind::kHome:
      return "home";
    case ServerEvent::Kind::kStop:
      return "stop";
    case ServerEvent::Kind::kLeds:
      return "leds";
  }
  return "?";
}

// ---------------------------------------------------------------------------
// KinematicDevices

KinematicDevices::KinematicDevices(int axes, int leds, milliseconds min_busy)
    : min_busy_(min_busy),
      axes_(static_cast<std::size_t>(std::max(axes, 0))),
      leds_(static_cast<std::size_t>(std::max(leds, 0)), false) {}

void KinematicDevices::advance(Axis& a, Clock::time_point now) {
  if (!a.moving) return;
  const double dt = std::chrono::duration<double>(now - a.t0).count();
  const double dist = a.target - a.start;
  const double travelled = std::min(std::fabs(dist), a.speed * dt);
  double pos = a.start + std::copysign(travelled, dist);
  if (a.stalled && std::fabs(pos - a.start) >= std::fabs(a.stall_at - a.start)) pos = a.stall_at;
  a.pos = pos;
  if (a.alarm_after && now - a.t0 >= *a.alarm_after) {
    a.moving = false;
    a.alarm = true;
    a.alarm_code = a.armed_code;
    a.alarm_after.reset();
    return;
  }
  if (!a.stalled && travelled >= std::fabs(dist) && now >= a.busy_until) {
    a.pos = a.target;
    a.moving = false;
  }
}

ServedDevices::AxisState KinematicDevices::axis(int i) {
  std::lock_guard lock(mutex_);
  Axis& a = axes_.at(static_cast<std::size_t>(i));
  advance(a, Clock::now());
  AxisState s;
  s.position = a.pos;
  s.true_position = a.pos;
  s.moving = a.moving;
  s.in_position = !a.moving && !a.alarm && std::fabs(a.pos - a.target) < 1e-9;
  s.alarm = a.alarm;
  s.alarm_code = a.alarm_code;
  s.homed = a.homed;
  s.enabled = a.enabled;
  return s;
}

void KinematicDevices::move(int i, double target, double speed) {
  std::lock_guard lock(mutex_);
  Axis& a = axes_.at(static_cast<std::size_t>(i));
  const auto now = Clock::now();
  advance(a, now);
  if (a.alarm || !a.enabled) return;  // a drive in alarm ignores motion commands
  a.start = a.pos;
  a.target = target;
  a.speed = speed > 0 ? speed : 1.0;
  a.t0 = now;
  a.busy_until = now + min_busy_;
  a.moving = true;
  a.stalled = a.stall_armed;
  a.stall_at = a.start + (target - a.start) * 0.5;
  a.stall_armed = false;
  if (a.armed_code != 0 && !a.alarm_after) a.armed_code = 0;
}

void KinematicDevices::home(int i) {
  move(i, 0.0, 100.0);
  std::lock_guard lock(mutex_);
  Axis& a = axes_.at(static_cast<std::size_t>(i));
  if (!a.moving) return;
  a.homed = true;
  // A homing sequence (search, back-off, index) takes a while even at 0.
  a.busy_until = std::max(a.busy_until, Clock::now() + std::chrono::milliseconds(200));
}

void KinematicDevices::stop(int i) {
  std::lock_guard lock(mutex_);
  Axis& a = axes_.at(static_cast<std::size_t>(i));
  advance(a, Clock::now());
  a.moving = false;
  a.stalled = false;
  a.target = a.pos;  // a stopped axis is where it stopped
}

void KinematicDevices::reset_alarm(int i) {
  std::lock_guard lock(mutex_);
  Axis& a = axes_.at(static_cast<std::size_t>(i));
  a.alarm = false;
  a.alarm_code = 0;
  a.target = a.pos;
}

void KinematicDevices::enable(int i) {
  std::lock_guard lock(mutex_);
  axes_.at(static_cast<std::size_t>(i)).enabled = true;
}

void KinematicDevices::set_led(int i, bool on) {
  std::lock_guard lock(mutex_);
  leds_.at(static_cast<std::size_t>(i)) = on;
}

bool KinematicDevices::led(int i) {
  std::lock_guard lock(mutex_);
  return leds_.at(static_cast<std::size_t>(i));
}

void KinematicDevices::arm_alarm(int i, milliseconds after, int code) {
  std::lock_guard lock(mutex_);
  Axis& a = axes_.at(static_cast<std::size_t>(i));
  if (after.count() == 0) {  // at once, moving or not
    advance(a, Clock::now());
    a.moving = false;
    a.target = a.pos;
    a.alarm = true;
    a.alarm_code = code;
    return;
  }
  a.alarm_after = after;
  a.armed_code = code;
}

void KinematicDevices::arm_stall(int i) {
  std::lock_guard lock(mutex_);
  axes_.at(static_cast<std::size_t>(i)).stall_armed = true;
}

void KinematicDevices::clear_faults() {
  std::lock_guard lock(mutex_);
  for (auto& a : axes_) {
    a.stall_armed = false;
    a.alarm_after.reset();
    if (a.stalled) {
      a.stalled = false;
      a.moving = false;
      a.target = a.pos;
    }
  }
}

// ---------------------------------------------------------------------------
// ScaledRealClock

ScaledRealClock::ScaledRealClock(double speedup)
    : speedup_(speedup > 0 ? speedup : 1.0), epoch_(std::chrono::steady_clock::now()) {}

Nanoseconds ScaledRealClock::now() const {
  const auto real = std::chrono::steady_clock::now() - epoch_;
  return Nanoseconds(static_cast<Nanoseconds::rep>(
      static_cast<double>(std::chrono::duration_cast<Nanoseconds>(real).count()) * speedup_));
}

void ScaledRealClock::sleep_for(Nanoseconds d) {
  if (d.count() <= 0) return;
  std::this_thread::sleep_for(
      Nanoseconds(static_cast<Nanoseconds::rep>(static_cast<double>(d.count()) / speedup_)));
}

// ---------------------------------------------------------------------------
// SimWorldDevices

namespace {
constexpr double kDegPerRad = 57.29577951308232;
// Real time. Long enough for a poller behind per-axis pulses (20 ms each on
// AZ) on a loaded machine; real homing sequences take longer still.
constexpr milliseconds kMinBusy{150};
}  // namespace

SimWorldDevices::SimWorldDevices(SimWorld& world)
    : world_(world), axes_(world.config().stage.axes) {
  const std::size_t n = axes_.size();
  pending_.assign(n, false);
  stall_armed_.assign(n, false);
  alarm_after_.assign(n, std::nullopt);
  alarm_code_.assign(n, 0);
  alarm_due_.assign(n, std::nullopt);
  busy_until_.assign(n, {});
  // Drives without an enable command (AZ, Leadshine) hold position at power-on.
  world_.stage_enable(true);
  target_ = world_.stage_status().actual;
}

int SimWorldDevices::led_count() const {
  return static_cast<int>(world_.led_count());
}

ServedDevices::AxisState SimWorldDevices::axis(int i) {
  const AxisKind kind = axes_.at(static_cast<std::size_t>(i));
  const double k = is_prismatic(kind) ? 1.0 : kDegPerRad;
  {
    std::lock_guard lock(mutex_);
    auto& due = alarm_due_[static_cast<std::size_t>(i)];
    if (due && std::chrono::steady_clock::now() >= due->at) {
      world_.inject_alarm(kind, due->code);
      due.reset();
    }
  }
  const StageStatus st = world_.stage_status();
  AxisState s;
  for (const auto& ax : st.axes) {
    if (ax.axis != kind) continue;
    s.position = ax.position * k;
    s.moving = ax.moving;
    s.in_position = ax.in_position && !ax.moving;
    s.alarm = ax.alarm_code != 0;
    s.alarm_code = static_cast<int>(ax.alarm_code);
    s.homed = ax.homed;
  }
  s.true_position = world_.true_axis_positions().get(kind) * k;
  s.enabled = world_.stage_enabled();
  std::lock_guard lock(mutex_);
  // The drive has taken the command: busy until it starts, and for a minimum
  // time (as drives hold their busy output), so a poller over a slow line
  // sees the edge even for a zero-length move.
  if (pending_[static_cast<std::size_t>(i)] || home_pending_ ||
      std::chrono::steady_clock::now() < busy_until_[static_cast<std::size_t>(i)]) {
    s.moving = true;
    s.in_position = false;
  }
  return s;
}

void SimWorldDevices::move(int i, double target, double) {
  std::lock_guard lock(mutex_);
  const AxisKind kind = axes_.at(static_cast<std::size_t>(i));
  target_.set(kind, is_prismatic(kind) ? target : target / kDegPerRad);
  pending_[static_cast<std::size_t>(i)] = true;
}

void SimWorldDevices::home(int i) {
  std::lock_guard lock(mutex_);
  home_pending_ = true;  // the world homes every axis at once
  busy_until_.at(static_cast<std::size_t>(i)) = std::chrono::steady_clock::now() + kMinBusy;
}

void SimWorldDevices::stop(int) {
  std::lock_guard lock(mutex_);
  std::fill(busy_until_.begin(), busy_until_.end(), std::chrono::steady_clock::time_point{});
  std::fill(pending_.begin(), pending_.end(), false);
  home_pending_ = false;
  world_.stage_stop();
}

void SimWorldDevices::reset_alarm(int) {
  (void)world_.stage_reset_alarm();
}

void SimWorldDevices::enable(int) {
  world_.stage_enable(true);
}

void SimWorldDevices::set_led(int i, bool on) {
  world_.set_led(static_cast<std::size_t>(i), on);
}

bool SimWorldDevices::led(int i) {
  const auto s = world_.led_states();
  return s.at(static_cast<std::size_t>(i));
}

void SimWorldDevices::arm_alarm(int i, milliseconds after, int code) {
  std::lock_guard lock(mutex_);
  if (after.count() == 0) {
    world_.inject_alarm(axes_.at(static_cast<std::size_t>(i)), static_cast<std::uint32_t>(code));
    return;
  }
  alarm_after_.at(static_cast<std::size_t>(i)) = after;
  alarm_code_.at(static_cast<std::size_t>(i)) = static_cast<std::uint32_t>(code);
}

void SimWorldDevices::arm_stall(int i) {
  std::lock_guard lock(mutex_);
  stall_armed_.at(static_cast<std::size_t>(i)) = true;
}

void SimWorldDevices::clear_faults() {
  std::lock_guard lock(mutex_);
  std::fill(stall_armed_.begin(), stall_armed_.end(), false);
  for (auto& a : alarm_after_) a.reset();
  for (auto& a : alarm_due_) a.reset();
  world_.clear_faults();
}

void SimWorldDevices::commit() {
  std::lock_guard lock(mutex_);
  const auto busy_until = std::chrono::steady_clock::now() + kMinBusy;
  if (home_pending_) {
    // Every axis' trigger asks for the same all-axes homing: start it once;
    // a refusal (already homing, alarm) shows in the status.
    if (world_.stage_home()) std::fill(busy_until_.begin(), busy_until_.end(), busy_until);
    home_pending_ = false;
    std::fill(pending_.begin(), pending_.end(), false);
    return;
  }
  if (std::none_of(pending_.begin(), pending_.end(), [](bool b) { return b; })) return;
  auto r = world_.stage_move(target_);
  if (!r && r.error().code == ErrorCode::kState && r.error().retryable) return;  // busy: later
  if (r)
    for (std::size_t i = 0; i < axes_.size(); ++i)
      if (pending_[i]) busy_until_[i] = busy_until;
  std::fill(pending_.begin(), pending_.end(), false);
  if (!r) return;  // alarm or disabled: the status shows it
  const auto now = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < axes_.size(); ++i) {
    if (stall_armed_[i]) {
      world_.inject_stall(axes_[i]);
      stall_armed_[i] = false;
    }
    if (alarm_after_[i]) {
      alarm_due_[i] = ArmedAlarm{now + *alarm_after_[i], alarm_code_[i]};
      alarm_after_[i].reset();
    }
  }
}

std::optional<std::array<double, 7>> SimWorldDevices::true_body_pose() {
  const solver::Rigid T = world_.true_T_world_body();
  const auto q = solver::canonical_quaternion(T.R);
  return std::array<double, 7>{T.t.x(), T.t.y(), T.t.z(), q.w(), q.x(), q.y(), q.z()};
}

// ---------------------------------------------------------------------------
// ModbusSimServer

namespace {

constexpr int kFaultBase = 9000;
constexpr int kTruthBase = 9100;
constexpr int kBodyTruthBase = 9200;

enum class Cmd { kMove, kHome, kStop, kReset, kEnable };

struct Trigger {
  Cmd cmd;
  int field = -1;
  int bit = -1;      // >= 0: a pulse of this bit (index into map.bits)
  double raw = 0.0;  // a write of this raw value
};

std::uint16_t* table_words(modbus_mapping_t* m, mb::Table t) {
  return t == mb::Table::kInputRegister ? m->tab_input_registers : m->tab_registers;
}

}  // namespace

struct ModbusSimServer::Image {
  modbus_mapping_t* mapping = nullptr;
  ~Image() {
    if (mapping) modbus_mapping_free(mapping);
  }
};

ModbusSimServer::ModbusSimServer(mb::RegisterMap map, ServedDevices& devices, ServerOptions options)
    : map_(std::move(map)), devices_(devices), options_(std::move(options)) {
  images_.resize(256);
}

ModbusSimServer::~ModbusSimServer() {
  stop();
}

void ModbusSimServer::inject(const FaultPlan& f) {
  std::lock_guard lock(mutex_);
  faults_ = f;
  if (f.alarm_axis >= 0 && f.alarm_axis < devices_.axis_count())
    devices_.arm_alarm(f.alarm_axis, milliseconds(f.alarm_after_ms), f.alarm_code);
  if (f.stall_axis >= 0 && f.stall_axis < devices_.axis_count()) devices_.arm_stall(f.stall_axis);
  faults_.alarm_axis = faults_.stall_axis = -1;
}

Result<void> ModbusSimServer::start() {
  if (options_.rtu_device.empty()) {
    if (options_.host != "127.0.0.1" && options_.host != "localhost")
      return fail(ErrorCode::kInvalidArgument,
                  "the simulator serves 127.0.0.1 only, not '" + options_.host + "'");
    modbus_t* ctx = modbus_new_tcp("127.0.0.1", options_.port);
    if (!ctx) return fail(ErrorCode::kIo, std::string("modbus_new_tcp: ") + modbus_strerror(errno));
    ctx_ = ctx;
    listen_fd_ = modbus_tcp_listen(ctx, 16);
    if (listen_fd_ < 0)
      return fail(Error{ErrorCode::kIo, std::string("cannot listen: ") + modbus_strerror(errno),
                        false, "sim server", "127.0.0.1:" + std::to_string(options_.port)});
    sockaddr_in addr{};
    socklen_t len = sizeof addr;
    getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
  } else {
    modbus_t* ctx =
        modbus_new_rtu(options_.rtu_device.c_str(), options_.baud, options_.parity, 8, 1);
    if (!ctx) return fail(ErrorCode::kIo, std::string("modbus_new_rtu: ") + modbus_strerror(errno));
    ctx_ = ctx;
    modbus_set_slave(ctx, options_.first_unit);
    if (modbus_connect(ctx) != 0)
      return fail(Error{ErrorCode::kIo, std::string("cannot open: ") + modbus_strerror(errno),
                        false, "sim server", options_.rtu_device});
  }
  stop_ = false;
  thread_ = std::thread([this] { run(); });
  return {};
}

void ModbusSimServer::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (listen_fd_ >= 0) ::close(listen_fd_);
  listen_fd_ = -1;
  if (ctx_) {
    modbus_t* ctx = static_cast<modbus_t*>(ctx_);
    if (!options_.rtu_device.empty()) modbus_close(ctx);
    modbus_free(ctx);
    ctx_ = nullptr;
  }
}

ModbusSimServer::Image& ModbusSimServer::image_for(int unit) {
  auto& slot = images_.at(static_cast<std::size_t>(std::clamp(unit, 0, 255)));
  if (!slot) {
    slot = std::make_unique<Image>();
    slot->mapping = modbus_mapping_new(65536, 65536, 65536, 65536);
  }
  return *slot;
}

namespace {

// The axes an image (unit) shows, with their index.
std::vector<int> axes_of(const mb::RegisterMap& map, int axis_count, int unit, int first_unit) {
  std::vector<int> out;
  if (map.addressing == mb::AxisAddressing::kStride) {
    for (int i = 0; i < axis_count; ++i) out.push_back(i);
  } else if (unit - first_unit >= 0 && unit - first_unit < axis_count) {
    out.push_back(unit - first_unit);
  }
  return out;
}

void put_field(modbus_mapping_t* m, const mb::RegisterMap& map, int field, int axis, double value) {
  const auto& f = map.fields[static_cast<std::size_t>(field)];
  const int addr = map.address_of(field, axis);
  if (mb::is_bit_table(f.table)) {
    std::uint8_t* bits = f.table == mb::Table::kCoil ? m->tab_bits : m->tab_input_bits;
    bits[addr] = value != 0 ? 1 : 0;
    return;
  }
  std::array<std::uint16_t, 2> words{};
  int count = 0;
  if (!mb::encode_raw(f.type, value / f.scale, f.format, words, count)) return;
  std::uint16_t* regs = table_words(m, f.table);
  for (int k = 0; k < count && addr + k < 65536; ++k) regs[addr + k] = words[k];
}

double get_field(modbus_mapping_t* m, const mb::RegisterMap& map, int field, int axis) {
  const auto& f = map.fields[static_cast<std::size_t>(field)];
  const int addr = map.address_of(field, axis);
  if (mb::is_bit_table(f.table))
    return (f.table == mb::Table::kCoil ? m->tab_bits : m->tab_input_bits)[addr];
  const std::uint16_t* regs = table_words(m, f.table);
  const int n = mb::register_count(f.type);
  std::uint16_t w[2] = {regs[addr], n == 2 && addr + 1 < 65536 ? regs[addr + 1] : std::uint16_t{0}};
  return mb::decode_raw(f.type, std::span<const std::uint16_t>(w, 2), f.format) * f.scale;
}

std::vector<Trigger> find_triggers(const mb::RegisterMap& map) {
  std::vector<Trigger> out;
  const auto add = [&](Cmd c, const mb::StepList& list) {
    for (auto it = list.rbegin(); it != list.rend(); ++it) {
      if (it->kind == mb::StepKind::kPulse) {
        out.push_back({c, map.bits[static_cast<std::size_t>(it->bit)].field, it->bit, 0});
        return;
      }
      if ((it->kind == mb::StepKind::kWrite || it->kind == mb::StepKind::kBlockWrite) &&
          !it->writes.empty()) {
        const auto& w = it->writes.back();
        const auto& f = map.fields[static_cast<std::size_t>(w.field)];
        out.push_back({c, w.field, -1, std::nearbyint(w.constant / f.scale)});
        return;
      }
    }
  };
  add(Cmd::kMove, map.move);
  add(Cmd::kHome, map.home);
  add(Cmd::kStop, map.stop);
  add(Cmd::kReset, map.reset_alarm);
  add(Cmd::kEnable, map.enable);
  return out;
}

int source_field(const mb::RegisterMap& map, mb::ValueSource src) {
  for (const auto& s : map.move)
    for (const auto& w : s.writes)
      if (w.source == src) return w.field;
  return -1;
}

}  // namespace

void ModbusSimServer::refresh(Image& img, int unit) {
  modbus_mapping_t* m = img.mapping;
  for (int axis : axes_of(map_, devices_.axis_count(), unit, options_.first_unit)) {
    const auto s = devices_.axis(axis);
    put_field(m, map_, map_.position_field, axis, s.position);
    if (map_.alarm_code_field >= 0) put_field(m, map_, map_.alarm_code_field, axis, s.alarm_code);
    for (const auto& b : map_.bits) {
      std::optional<bool> v;
      if (b.name == mb::bit_role::kBusy)
        v = s.moving;
      else if (b.name == mb::bit_role::kInPosition)
        v = s.in_position;
      else if (b.name == mb::bit_role::kAlarm)
        v = s.alarm;
      else if (b.name == mb::bit_role::kReady)
        v = !s.alarm && !s.moving && s.enabled;
      else if (b.name == mb::bit_role::kHomed)
        v = s.homed;
      else if (b.name == mb::bit_role::kEnabled)
        v = s.enabled;
      if (!v) continue;
      const auto& f = map_.fields[static_cast<std::size_t>(b.field)];
      std::uint16_t& word = table_words(m, f.table)[map_.address_of(b.field, axis)];
      const std::uint16_t mask = static_cast<std::uint16_t>(1u << b.bit);
      word = static_cast<std::uint16_t>(*v ? (word | mask) : (word & ~mask));
    }
    // Simulator truth: f32 true position, high word first.
    const auto words = mb::encode_f32(static_cast<float>(s.true_position), {});
    m->tab_input_registers[kTruthBase + 2 * axis] = words[0];
    m->tab_input_registers[kTruthBase + 2 * axis + 1] = words[1];
  }
  for (int i = 0; i < devices_.led_count() && i < 65536; ++i)
    m->tab_bits[i] = devices_.led(i) ? 1 : 0;
  if (const auto pose = devices_.true_body_pose()) {
    for (std::size_t k = 0; k < pose->size(); ++k) {
      const auto w = mb::encode_f32(static_cast<float>((*pose)[k]), {});
      m->tab_input_registers[kBodyTruthBase + 2 * k] = w[0];
      m->tab_input_registers[kBodyTruthBase + 2 * k + 1] = w[1];
    }
  }
}

void ModbusSimServer::apply_fault_registers(Image& img) {
  std::uint16_t* r = img.mapping->tab_registers + kFaultBase;
  FaultPlan f = faults_;
  if (r[1] > 0) {
    f.late_reply_ms = r[0];
    f.late_reply_count = r[1];
  }
  if (r[3] > 0) {
    f.exception_code = r[2];
    f.exception_count = r[3];
  }
  f.drop_connections = r[4] == 1;
  f.alarm_axis = static_cast<int>(r[5]) - 1;
  f.alarm_after_ms = r[6];
  f.alarm_code = r[7];
  f.stall_axis = static_cast<int>(r[8]) - 1;
  if (r[9] == 1) {  // clear every pending fault
    f = FaultPlan{};
    devices_.clear_faults();
  }
  std::fill(r, r + 10, std::uint16_t{0});  // one-shot: the plan now holds them
  if (f.alarm_axis >= 0 && f.alarm_axis < devices_.axis_count())
    devices_.arm_alarm(f.alarm_axis, milliseconds(f.alarm_after_ms), f.alarm_code);
  if (f.stall_axis >= 0 && f.stall_axis < devices_.axis_count()) devices_.arm_stall(f.stall_axis);
  f.alarm_axis = f.stall_axis = -1;
  faults_ = f;
}

void ModbusSimServer::react(Image& img, int unit, const std::uint8_t* req, int header) {
  const int fc = req[header];
  const int addr = (req[header + 1] << 8) | req[header + 2];
  int count = 0;
  bool regs = false;
  if (fc == 5)
    count = 1;
  else if (fc == 15)
    count = (req[header + 3] << 8) | req[header + 4];
  else if (fc == 6)
    count = 1, regs = true;
  else if (fc == 16)
    count = (req[header + 3] << 8) | req[header + 4], regs = true;
  else
    return;
  modbus_mapping_t* m = img.mapping;
  // Apply the write to the image now, so the device acts BEFORE the reply
  // acknowledges it (as a drive does); modbus_reply() then writes the same.
  if (addr + count > 65536) return;
  const std::uint8_t* data = req + header + 5;  // fc15/16: byte count, then data
  if (fc == 5) m->tab_bits[addr] = req[header + 3] == 0xFF ? 1 : 0;
  if (fc == 15)
    for (int i = 0; i < count; ++i) m->tab_bits[addr + i] = (data[1 + i / 8] >> (i % 8)) & 1;
  if (fc == 6)
    m->tab_registers[addr] = static_cast<std::uint16_t>((req[header + 3] << 8) | req[header + 4]);
  if (fc == 16)
    for (int i = 0; i < count; ++i)
      m->tab_registers[addr + i] =
          static_cast<std::uint16_t>((data[1 + 2 * i] << 8) | data[2 + 2 * i]);
  const auto received = std::chrono::steady_clock::now();
  auto event = [&](ServerEvent::Kind kind, int axis) {
    if (!options_.on_event) return;
    ServerEvent e{kind, received, axis, 0};
    if (kind == ServerEvent::Kind::kLeds)
      for (int i = 0; i < devices_.led_count(); ++i) e.leds_on += devices_.led(i) ? 1 : 0;
    options_.on_event(e);
  };
  if (!regs) {
    for (int i = addr; i < addr + count && i < devices_.led_count(); ++i)
      devices_.set_led(i, m->tab_bits[i] != 0);
    event(ServerEvent::Kind::kLeds, -1);
    return;
  }
  if (addr <= kFaultBase + 9 && addr + count > kFaultBase) apply_fault_registers(img);

  const std::vector<Trigger> triggers = find_triggers(map_);
  const int target_f = source_field(map_, mb::ValueSource::kTarget);
  const int speed_f = source_field(map_, mb::ValueSource::kSpeed);
  for (int axis : axes_of(map_, devices_.axis_count(), unit, options_.first_unit)) {
    for (const auto& t : triggers) {
      const auto& f = map_.fields[static_cast<std::size_t>(t.field)];
      const int a = map_.address_of(t.field, axis);
      const int n = mb::register_count(f.type);
      if (f.table != mb::Table::kHoldingRegister || a + n <= addr || a >= addr + count) continue;
      bool fire = false;
      if (t.bit >= 0) {
        fire = (m->tab_registers[a] >> map_.bits[static_cast<std::size_t>(t.bit)].bit) & 1u;
      } else {
        fire = std::nearbyint(get_field(m, map_, t.field, axis) / f.scale) == t.raw;
      }
      if (!fire) continue;
      switch (t.cmd) {
        case Cmd::kMove: {
          const double target = target_f >= 0 ? get_field(m, map_, target_f, axis) : 0.0;
          const double speed = speed_f >= 0 ? get_field(m, map_, speed_f, axis) : map_.motion.speed;
          devices_.move(axis, target, speed);
          event(ServerEvent::Kind::kMove, axis);
          break;
        }
        case Cmd::kHome:
          devices_.home(axis);
          event(ServerEvent::Kind::kHome, axis);
          break;
        case Cmd::kStop:
          devices_.stop(axis);
          event(ServerEvent::Kind::kStop, axis);
          break;
        case Cmd::kReset:
          devices_.reset_alarm(axis);
          break;
        case Cmd::kEnable:
          devices_.enable(axis);
          break;
      }
    }
  }
}

ModbusSimServer::Outcome ModbusSimServer::serve_one(void* raw_ctx) {
  modbus_t* ctx = static_cast<modbus_t*>(raw_ctx);
  std::uint8_t query[MODBUS_TCP_MAX_ADU_LENGTH];
  const int rc = modbus_receive(ctx, query);
  if (rc < 0) return Outcome::kClosed;   // the peer went away (TCP) or a bad frame (RTU)
  if (rc == 0) return Outcome::kServed;  // RTU: a request for another unit
  const int header = modbus_get_header_length(ctx);
  const int unit = query[header - 1];
  const int fc = query[header];
  const int addr = (query[header + 1] << 8) | query[header + 2];
  const bool exempt = addr >= kFaultBase && fc >= 1 && fc <= 16;
  int delay_ms = 0;
  bool drop = false;
  {
    std::lock_guard lock(mutex_);
    Image& img = image_for(unit);
    if (fc >= 1 && fc <= 4) devices_.commit();
    refresh(img, unit);
    if (!exempt && faults_.exception_count > 0) {
      --faults_.exception_count;
      ++served_;  // counted before the peer can see the reply
      modbus_reply_exception(ctx, query, static_cast<unsigned>(faults_.exception_code));
      return Outcome::kServed;
    }
    if (!exempt && faults_.late_reply_count > 0) {
      --faults_.late_reply_count;
      delay_ms = faults_.late_reply_ms;
    }
  }
  if (delay_ms > 0) std::this_thread::sleep_for(milliseconds(delay_ms));
  {
    std::lock_guard lock(mutex_);
    Image& img = image_for(unit);
    if (delay_ms > 0) refresh(img, unit);
    react(img, unit, query, header);
    ++served_;  // counted before the peer can see the reply
    modbus_reply(ctx, query, rc, img.mapping);
    // The fault-control registers are one-shot: the reply wrote them back.
    std::fill(img.mapping->tab_registers + kFaultBase, img.mapping->tab_registers + kFaultBase + 10,
              std::uint16_t{0});
    drop = faults_.drop_connections;
    faults_.drop_connections = false;
  }
  return drop ? Outcome::kDropAll : Outcome::kServed;
}

void ModbusSimServer::run() {
  modbus_t* ctx = static_cast<modbus_t*>(ctx_);
  if (!options_.rtu_device.empty()) {
    const int fd = modbus_get_socket(ctx);
    while (!stop_) {
      fd_set set;
      FD_ZERO(&set);
      FD_SET(fd, &set);
      timeval tv{0, 50000};
      if (select(fd + 1, &set, nullptr, nullptr, &tv) <= 0) continue;
      // A garbled frame on a serial line is not a disconnection.
      if (serve_one(ctx) == Outcome::kClosed) modbus_flush(ctx);
    }
    return;
  }
  std::vector<int> clients;
  while (!stop_) {
    fd_set set;
    FD_ZERO(&set);
    FD_SET(listen_fd_, &set);
    int maxfd = listen_fd_;
    for (int c : clients) {
      FD_SET(c, &set);
      maxfd = std::max(maxfd, c);
    }
    timeval tv{0, 50000};
    if (select(maxfd + 1, &set, nullptr, nullptr, &tv) <= 0) continue;
    if (FD_ISSET(listen_fd_, &set)) {
      const int c = ::accept(listen_fd_, nullptr, nullptr);
      if (c >= 0) clients.push_back(c);
    }
    bool drop_all = false;
    for (auto it = clients.begin(); it != clients.end();) {
      if (!FD_ISSET(*it, &set)) {
        ++it;
        continue;
      }
      modbus_set_socket(ctx, *it);
      const Outcome o = serve_one(ctx);
      if (o == Outcome::kServed) {
        ++it;
        continue;
      }
      drop_all = drop_all || o == Outcome::kDropAll;
      ::close(*it);
      it = clients.erase(it);
    }
    if (drop_all) {
      for (int c : clients) ::close(c);
      clients.clear();
    }
  }
  for (int c : clients) ::close(c);
  modbus_set_socket(ctx, -1);
}

}  // namespace ypsrig::drivers::sim
