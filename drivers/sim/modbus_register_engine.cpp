#include "ypsrig/drivers/sim/modbus_register_engine.hpp"

#include <algorithm>
#include <array>
#include <cmath>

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

namespace {

constexpr int kAddresses = 65536;
// The Modbus application protocol's per-request quantities (V1.1b3, 6.1–6.12).
constexpr int kMaxReadBits = 2000;
constexpr int kMaxWriteBits = 1968;
constexpr int kMaxReadRegisters = 125;
constexpr int kMaxWriteRegisters = 123;

constexpr std::uint8_t kIllegalFunction = 1;
constexpr std::uint8_t kIllegalAddress = 2;
constexpr std::uint8_t kIllegalValue = 3;

enum class Cmd { kMove, kHome, kStop, kReset, kEnable };

int be16(std::span<const std::uint8_t> p, std::size_t at) {
  return (p[at] << 8) | p[at + 1];
}

void put_be16(std::vector<std::uint8_t>& out, int v) {
  out.push_back(static_cast<std::uint8_t>((v >> 8) & 0xFF));
  out.push_back(static_cast<std::uint8_t>(v & 0xFF));
}

std::vector<std::uint8_t> exception_pdu(int fc, std::uint8_t code) {
  return {static_cast<std::uint8_t>((fc | 0x80) & 0xFF), code};
}

// A request's address and quantity (1 for fc05/fc06), or the exception that
// rejects it (0: valid).
struct Shape {
  int addr = 0;
  int count = 0;
  std::uint8_t exception = 0;
};

Shape check(std::span<const std::uint8_t> pdu) {
  const int fc = pdu.empty() ? 0 : pdu[0];
  const auto value_error = [] { return Shape{0, 0, kIllegalValue}; };
  switch (fc) {
    case 1:
    case 2:
    case 3:
    case 4: {
      if (pdu.size() != 5) return value_error();
      const int max = fc <= 2 ? kMaxReadBits : kMaxReadRegisters;
      const Shape s{be16(pdu, 1), be16(pdu, 3), 0};
      if (s.count < 1 || s.count > max) return value_error();
      if (s.addr + s.count > kAddresses) return {s.addr, s.count, kIllegalAddress};
      return s;
    }
    case 5:
    case 6: {
      if (pdu.size() != 5) return value_error();
      if (fc == 5 && be16(pdu, 3) != 0x0000 && be16(pdu, 3) != 0xFF00) return value_error();
      return {be16(pdu, 1), 1, 0};
    }
    case 15:
    case 16: {
      if (pdu.size() < 6) return value_error();
      const Shape s{be16(pdu, 1), be16(pdu, 3), 0};
      const int max = fc == 15 ? kMaxWriteBits : kMaxWriteRegisters;
      const int bytes = fc == 15 ? (s.count + 7) / 8 : 2 * s.count;
      if (s.count < 1 || s.count > max || pdu[5] != bytes ||
          pdu.size() != 6 + static_cast<std::size_t>(bytes))
        return value_error();
      if (s.addr + s.count > kAddresses) return {s.addr, s.count, kIllegalAddress};
      return s;
    }
    default:
      return {0, 0, kIllegalFunction};
  }
}

}  // namespace

struct RegisterEngine::Image {
  std::vector<std::uint8_t> coils = std::vector<std::uint8_t>(kAddresses, 0);
  std::vector<std::uint8_t> inputs = std::vector<std::uint8_t>(kAddresses, 0);
  std::vector<std::uint16_t> holding = std::vector<std::uint16_t>(kAddresses, 0);
  std::vector<std::uint16_t> input_regs = std::vector<std::uint16_t>(kAddresses, 0);

  std::vector<std::uint16_t>& words(mb::Table t) {
    return t == mb::Table::kInputRegister ? input_regs : holding;
  }
  std::vector<std::uint8_t>& bits(mb::Table t) { return t == mb::Table::kCoil ? coils : inputs; }
};

struct RegisterEngine::Trigger {
  Cmd cmd;
  int field = -1;
  int bit = -1;      // >= 0: a pulse of this bit (index into map.bits)
  double raw = 0.0;  // a write of this raw value
};

namespace {

bool in_image(int addr, int n = 1) {
  return addr >= 0 && addr + n <= kAddresses;
}

}  // namespace

RegisterEngine::RegisterEngine(mb::RegisterMap map, ServedDevices& devices, int first_unit,
                               std::function<void(const ServerEvent&)> on_event)
    : map_(std::move(map)),
      devices_(devices),
      first_unit_(first_unit),
      on_event_(std::move(on_event)) {
  images_.resize(256);
  const auto add = [&](Cmd c, const mb::StepList& list) {
    for (auto it = list.rbegin(); it != list.rend(); ++it) {
      if (it->kind == mb::StepKind::kPulse) {
        triggers_.push_back({c, map_.bits[static_cast<std::size_t>(it->bit)].field, it->bit, 0});
        return;
      }
      if ((it->kind == mb::StepKind::kWrite || it->kind == mb::StepKind::kBlockWrite) &&
          !it->writes.empty()) {
        const auto& w = it->writes.back();
        const auto& f = map_.fields[static_cast<std::size_t>(w.field)];
        triggers_.push_back({c, w.field, -1, std::nearbyint(w.constant / f.scale)});
        return;
      }
    }
  };
  add(Cmd::kMove, map_.move);
  add(Cmd::kHome, map_.home);
  add(Cmd::kStop, map_.stop);
  add(Cmd::kReset, map_.reset_alarm);
  add(Cmd::kEnable, map_.enable);
  const auto source_field = [&](mb::ValueSource src) {
    for (const auto& s : map_.move)
      for (const auto& w : s.writes)
        if (w.source == src) return w.field;
    return -1;
  };
  target_field_ = source_field(mb::ValueSource::kTarget);
  speed_field_ = source_field(mb::ValueSource::kSpeed);
}

RegisterEngine::~RegisterEngine() = default;

RegisterEngine::Image& RegisterEngine::image_for(int unit) {
  auto& slot = images_.at(static_cast<std::size_t>(std::clamp(unit, 0, 255)));
  if (!slot) slot = std::make_unique<Image>();
  return *slot;
}

void RegisterEngine::inject(const FaultPlan& f) {
  std::lock_guard lock(mutex_);
  faults_ = f;
  if (f.alarm_axis >= 0 && f.alarm_axis < devices_.axis_count())
    devices_.arm_alarm(f.alarm_axis, milliseconds(f.alarm_after_ms), f.alarm_code);
  if (f.stall_axis >= 0 && f.stall_axis < devices_.axis_count()) devices_.arm_stall(f.stall_axis);
  faults_.alarm_axis = faults_.stall_axis = -1;
}

FaultPlan RegisterEngine::faults() const {
  std::lock_guard lock(mutex_);
  return faults_;
}

std::uint64_t RegisterEngine::requests() const {
  std::lock_guard lock(mutex_);
  return requests_;
}

std::uint16_t RegisterEngine::word(int unit, mb::Table table, int address) const {
  std::lock_guard lock(mutex_);
  if (unit < 0 || unit > 255 || !in_image(address)) return 0;
  const auto& slot = images_[static_cast<std::size_t>(unit)];
  if (!slot) return 0;
  const auto a = static_cast<std::size_t>(address);
  if (mb::is_bit_table(table)) return slot->bits(table)[a];
  return slot->words(table)[a];
}

std::vector<int> RegisterEngine::axes_of(int unit) const {
  std::vector<int> out;
  const int n = devices_.axis_count();
  if (map_.addressing == mb::AxisAddressing::kStride) {
    for (int i = 0; i < n; ++i) out.push_back(i);
  } else if (unit - first_unit_ >= 0 && unit - first_unit_ < n) {
    out.push_back(unit - first_unit_);
  }
  return out;
}

namespace {

void put_field(RegisterEngine::Image& m, const mb::RegisterMap& map, int field, int axis,
               double value) {
  const auto& f = map.fields[static_cast<std::size_t>(field)];
  const int addr = map.address_of(field, axis);
  if (!in_image(addr)) return;
  if (mb::is_bit_table(f.table)) {
    m.bits(f.table)[static_cast<std::size_t>(addr)] = value != 0 ? 1 : 0;
    return;
  }
  std::array<std::uint16_t, 2> words{};
  int count = 0;
  if (!mb::encode_raw(f.type, value / f.scale, f.format, words, count)) return;
  auto& regs = m.words(f.table);
  for (int k = 0; k < count && in_image(addr + k); ++k)
    regs[static_cast<std::size_t>(addr + k)] = words[static_cast<std::size_t>(k)];
}

double get_field(RegisterEngine::Image& m, const mb::RegisterMap& map, int field, int axis) {
  const auto& f = map.fields[static_cast<std::size_t>(field)];
  const int addr = map.address_of(field, axis);
  if (!in_image(addr)) return 0.0;
  if (mb::is_bit_table(f.table)) return m.bits(f.table)[static_cast<std::size_t>(addr)];
  const auto& regs = m.words(f.table);
  const int n = mb::register_count(f.type);
  const std::uint16_t w[2] = {
      regs[static_cast<std::size_t>(addr)],
      n == 2 && in_image(addr + 1) ? regs[static_cast<std::size_t>(addr + 1)] : std::uint16_t{0}};
  return mb::decode_raw(f.type, std::span<const std::uint16_t>(w, 2), f.format) * f.scale;
}

void put_f32(std::vector<std::uint16_t>& regs, int addr, double v) {
  const auto w = mb::encode_f32(static_cast<float>(v), {});
  regs[static_cast<std::size_t>(addr)] = w[0];
  regs[static_cast<std::size_t>(addr + 1)] = w[1];
}

}  // namespace

void RegisterEngine::refresh(Image& img, int unit) {
  for (int axis : axes_of(unit)) {
    const auto s = devices_.axis(axis);
    put_field(img, map_, map_.position_field, axis, s.position);
    if (map_.alarm_code_field >= 0) put_field(img, map_, map_.alarm_code_field, axis, s.alarm_code);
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
      const int addr = map_.address_of(b.field, axis);
      if (!v || !in_image(addr)) continue;
      const auto& f = map_.fields[static_cast<std::size_t>(b.field)];
      std::uint16_t& word = img.words(f.table)[static_cast<std::size_t>(addr)];
      const auto mask = static_cast<std::uint16_t>(1u << b.bit);
      word = static_cast<std::uint16_t>(*v ? (word | mask) : (word & ~mask));
    }
    put_f32(img.input_regs, kTruthRegisterBase + 2 * axis, s.true_position);
  }
  for (int i = 0; i < devices_.led_count() && i < kAddresses; ++i)
    img.coils[static_cast<std::size_t>(i)] = devices_.led(i) ? 1 : 0;
  if (const auto pose = devices_.true_body_pose())
    for (std::size_t k = 0; k < pose->size(); ++k)
      put_f32(img.input_regs, kBodyTruthRegisterBase + 2 * static_cast<int>(k), (*pose)[k]);
}

void RegisterEngine::apply_fault_registers(Image& img) {
  const std::uint16_t* r = img.holding.data() + kFaultRegisterBase;
  FaultPlan f = faults_;
  if (r[1] > 0) {
    f.late_reply_ms = r[0];
    f.late_reply_count = r[1];
  }
  if (r[3] > 0) {
    f.exception_code = r[2];
    f.exception_count = r[3];
  }
  f.drop_connections = f.drop_connections || r[4] == 1;
  f.alarm_axis = static_cast<int>(r[5]) - 1;
  f.alarm_after_ms = r[6];
  f.alarm_code = r[7];
  f.stall_axis = static_cast<int>(r[8]) - 1;
  if (r[9] == 1) {  // clear every pending fault
    f = FaultPlan{};
    devices_.clear_faults();
  }
  // One-shot: the plan now holds them.
  std::fill_n(img.holding.begin() + kFaultRegisterBase, kFaultRegisterCount, std::uint16_t{0});
  if (f.alarm_axis >= 0 && f.alarm_axis < devices_.axis_count())
    devices_.arm_alarm(f.alarm_axis, milliseconds(f.alarm_after_ms), f.alarm_code);
  if (f.stall_axis >= 0 && f.stall_axis < devices_.axis_count()) devices_.arm_stall(f.stall_axis);
  f.alarm_axis = f.stall_axis = -1;
  faults_ = f;
}

// Writes a checked fc05/06/15/16 request into the image.
void RegisterEngine::apply_write(Image& img, std::span<const std::uint8_t> pdu) {
  const int fc = pdu[0];
  const int addr = be16(pdu, 1);
  const auto a = static_cast<std::size_t>(addr);
  if (fc == 5) img.coils[a] = be16(pdu, 3) == 0xFF00 ? 1 : 0;
  if (fc == 6) img.holding[a] = static_cast<std::uint16_t>(be16(pdu, 3));
  if (fc < 15) return;
  const auto n = static_cast<std::size_t>(be16(pdu, 3));
  const std::span<const std::uint8_t> data = pdu.subspan(6);  // after the byte count
  if (fc == 15)
    for (std::size_t i = 0; i < n; ++i) img.coils[a + i] = (data[i / 8] >> (i % 8)) & 1;
  if (fc == 16)
    for (std::size_t i = 0; i < n; ++i)
      img.holding[a + i] = static_cast<std::uint16_t>(be16(data, 2 * i));
}

void RegisterEngine::react(Image& img, int unit, int fc, int addr, int count,
                           std::chrono::steady_clock::time_point received) {
  auto event = [&](ServerEvent::Kind kind, int axis) {
    if (!on_event_) return;
    ServerEvent e{kind, received, axis, 0};
    if (kind == ServerEvent::Kind::kLeds)
      for (int i = 0; i < devices_.led_count(); ++i) e.leds_on += devices_.led(i) ? 1 : 0;
    on_event_(e);
  };
  if (fc == 5 || fc == 15) {
    for (int i = addr; i < addr + count && i < devices_.led_count(); ++i)
      devices_.set_led(i, img.coils[static_cast<std::size_t>(i)] != 0);
    event(ServerEvent::Kind::kLeds, -1);
    return;
  }
  if (addr < kFaultRegisterBase + kFaultRegisterCount && addr + count > kFaultRegisterBase)
    apply_fault_registers(img);

  for (int axis : axes_of(unit)) {
    for (const auto& t : triggers_) {
      const auto& f = map_.fields[static_cast<std::size_t>(t.field)];
      const int a = map_.address_of(t.field, axis);
      const int n = mb::register_count(f.type);
      if (f.table != mb::Table::kHoldingRegister || !in_image(a) || a + n <= addr ||
          a >= addr + count)
        continue;
      bool fire = false;
      if (t.bit >= 0) {
        fire = (img.holding[static_cast<std::size_t>(a)] >>
                map_.bits[static_cast<std::size_t>(t.bit)].bit) &
               1u;
      } else {
        fire = std::nearbyint(get_field(img, map_, t.field, axis) / f.scale) == t.raw;
      }
      if (!fire) continue;
      switch (t.cmd) {
        case Cmd::kMove: {
          const double target = target_field_ >= 0 ? get_field(img, map_, target_field_, axis) : 0;
          const double speed =
              speed_field_ >= 0 ? get_field(img, map_, speed_field_, axis) : map_.motion.speed;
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

EngineReply RegisterEngine::handle(int unit, std::span<const std::uint8_t> pdu,
                                   std::chrono::steady_clock::time_point received) {
  std::lock_guard lock(mutex_);
  ++requests_;  // counted before the peer can see the reply
  const int fc = pdu.empty() ? 0 : pdu[0];
  const Shape s = check(pdu);
  if (s.exception != 0) return {exception_pdu(fc, s.exception), {}, false};

  EngineReply out;
  if (s.addr < kFaultRegisterBase) {  // fault-control and truth addresses are exempt
    if (faults_.exception_count > 0) {
      --faults_.exception_count;
      out.pdu = exception_pdu(fc, static_cast<std::uint8_t>(faults_.exception_code & 0xFF));
      return out;
    }
    if (faults_.late_reply_count > 0) {
      --faults_.late_reply_count;
      out.delay = milliseconds(faults_.late_reply_ms);
    }
  }
  Image& img = image_for(unit);
  if (fc >= 1 && fc <= 4) devices_.commit();
  refresh(img, unit);
  const auto a = static_cast<std::size_t>(s.addr);
  const auto n = static_cast<std::size_t>(s.count);
  out.pdu.push_back(static_cast<std::uint8_t>(fc));
  switch (fc) {
    case 1:
    case 2: {
      const auto& bits = img.bits(fc == 1 ? mb::Table::kCoil : mb::Table::kDiscreteInput);
      out.pdu.push_back(static_cast<std::uint8_t>((n + 7) / 8));
      out.pdu.resize(2 + (n + 7) / 8, 0);
      for (std::size_t i = 0; i < n; ++i)
        if (bits[a + i]) out.pdu[2 + i / 8] |= static_cast<std::uint8_t>(1u << (i % 8));
      break;
    }
    case 3:
    case 4: {
      const auto& regs =
          img.words(fc == 3 ? mb::Table::kHoldingRegister : mb::Table::kInputRegister);
      out.pdu.push_back(static_cast<std::uint8_t>(2 * n));
      for (std::size_t i = 0; i < n; ++i) put_be16(out.pdu, regs[a + i]);
      break;
    }
    default:  // 5, 6, 15, 16: the device acts before the reply acknowledges the write
      apply_write(img, pdu);
      react(img, unit, fc, s.addr, s.count, received);
      out.pdu.insert(out.pdu.end(), pdu.begin() + 1, pdu.begin() + 5);  // address, value/quantity
      break;
  }
  out.drop_all = faults_.drop_connections;
  faults_.drop_connections = false;
  return out;
}

}  // namespace ypsrig::drivers::sim
