#include "ypsrig/rig/config/register_map_file.hpp"

#include "ypsrig/rig/config/file_kind.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ypsrig::rig {

namespace mb = drivers::modbus;

namespace {

int get_ranged_int(const YamlNode& n, const std::string& key, long long fallback, long long lo,
                   long long hi, const std::string& what) {
  const std::string expected = what + " from " + std::to_string(lo) + " to " + std::to_string(hi);
  if (!n.has(key)) return static_cast<int>(fallback);
  const YamlNode v = n.at(key);
  const long long x = v.as_int(expected);
  if (x < lo || x > hi) v.fail(expected);
  return static_cast<int>(x);
}

std::chrono::milliseconds get_ms(const YamlNode& n, const std::string& key,
                                 std::chrono::milliseconds fallback, long long lo = 0,
                                 long long hi = 3'600'000) {
  return std::chrono::milliseconds(
      get_ranged_int(n, key, fallback.count(), lo, hi, "a duration in ms"));
}

mb::Table parse_table(const YamlNode& n) {
  const std::string t = n.as_string();
  if (t == "holding") return mb::Table::kHoldingRegister;
  if (t == "input") return mb::Table::kInputRegister;
  if (t == "coil") return mb::Table::kCoil;
  if (t == "discrete") return mb::Table::kDiscreteInput;
  n.fail("one of holding, input, coil, discrete");
}

mb::FieldType parse_type(const YamlNode& n) {
  const std::string t = n.as_string();
  if (t == "u16") return mb::FieldType::kU16;
  if (t == "i16") return mb::FieldType::kI16;
  if (t == "u32") return mb::FieldType::kU32;
  if (t == "i32") return mb::FieldType::kI32;
  if (t == "f32") return mb::FieldType::kF32;
  n.fail("one of u16, i16, u32, i32, f32");
}

mb::FieldSpec parse_field(const std::string& name, const YamlNode& n) {
  n.expect_keys({"table", "address", "type", "scale", "word_order", "byte_order"});
  mb::FieldSpec f;
  f.name = name;
  f.table = n.has("table") ? parse_table(n.at("table")) : mb::Table::kHoldingRegister;
  f.address = get_ranged_int(n, "address", -1, 0, 65535, "a 0-based address");
  if (!n.has("address")) n.fail("a mapping with 'address'");
  f.type = n.has("type") ? parse_type(n.at("type")) : mb::FieldType::kU16;
  if (mb::is_bit_table(f.table) && f.type != mb::FieldType::kU16)
    n.at("type").fail("u16 (or no type) for a coil or discrete input");
  f.scale = n.get_double("scale", 1.0, "a non-zero scale (physical units per count)");
  if (!(std::isfinite(f.scale) && f.scale != 0)) n.at("scale").fail("a finite non-zero scale");
  if (auto w = n.find("word_order")) {
    const std::string s = w->as_string();
    if (s == "high_first")
      f.format.word = mb::WordOrder::kHighFirst;
    else if (s == "low_first")
      f.format.word = mb::WordOrder::kLowFirst;
    else
      w->fail("high_first or low_first");
  }
  if (auto b = n.find("byte_order")) {
    const std::string s = b->as_string();
    if (s == "big")
      f.format.byte = mb::ByteOrder::kBig;
    else if (s == "swapped")
      f.format.byte = mb::ByteOrder::kSwapped;
    else
      b->fail("big or swapped");
  }
  if (f.address + mb::register_count(f.type) > 65536)
    n.at("address").fail("a field inside 0..65535");
  return f;
}

struct Ctx {
  mb::RegisterMap& map;

  int field(const YamlNode& n) const {
    const std::string name = n.as_string("a field name");
    if (auto i = map.field_index(name)) return *i;
    n.fail("the name of a field declared under 'fields'");
  }
  int bit(const YamlNode& n) const {
    const std::string name = n.as_string("a bit name");
    if (auto i = map.bit_index(name)) return *i;
    n.fail("the name of a bit declared under 'bits'");
  }

  mb::Condition condition(const YamlNode& n, bool any) const {
    mb::Condition c;
    c.any = any;
    for (const auto& [key, value] : n.entries()) {
      if (auto i = map.bit_index(key)) {
        c.terms.push_back({*i, value.as_bool()});
      } else {
        value.fail("a condition keyed by bits declared under 'bits' (unknown bit '" + key + "')");
      }
    }
    if (c.terms.empty()) n.fail("a non-empty mapping of bit: true|false");
    return c;
  }

  mb::FieldWrite write(const YamlNode& n) const {
    n.expect_keys({"field", "value"});
    mb::FieldWrite w;
    w.field = field(n.at("field"));
    const auto& spec = map.fields[static_cast<std::size_t>(w.field)];
    if (!mb::is_writable(spec.table)) n.at("field").fail("a holding register or coil field");
    const YamlNode v = n.at("value");
    const std::string text = v.scalar_text();
    if (!text.empty() && text[0] == '$') {
      if (text == "$target")
        w.source = mb::ValueSource::kTarget;
      else if (text == "$speed")
        w.source = mb::ValueSource::kSpeed;
      else if (text == "$accel")
        w.source = mb::ValueSource::kAccel;
      else if (text == "$decel")
        w.source = mb::ValueSource::kDecel;
      else if (text == "$axis")
        w.source = mb::ValueSource::kAxisNumber;
      else
        v.fail("a number or one of $target, $speed, $accel, $decel, $axis");
    } else {
      const std::string expected = "a number (physical units of the field) or a $parameter";
      const bool hex = text.size() > 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X');
      w.constant = hex ? static_cast<double>(v.as_int(expected)) : v.as_double(expected);
      std::array<std::uint16_t, 2> words{};
      int count = 0;
      if (!mb::encode_raw(spec.type, w.constant / spec.scale, spec.format, words, count))
        v.fail(std::string("a value that fits the field's type ") + mb::to_string(spec.type));
    }
    return w;
  }

  mb::Step step(const YamlNode& n) const {
    n.expect_keys({"write", "block_write", "pulse", "wait", "sleep_ms"});
    if (n.raw().size() != 1) n.fail("exactly one of write, block_write, pulse, wait, sleep_ms");
    mb::Step s;
    if (auto w = n.find("write")) {
      s.kind = mb::StepKind::kWrite;
      s.writes.push_back(write(*w));
    } else if (auto b = n.find("block_write")) {
      s.kind = mb::StepKind::kBlockWrite;
      for (const auto& item : b->items()) s.writes.push_back(write(item));
      if (s.writes.empty()) b->fail("a non-empty list of {field, value}");
      const auto& first = map.fields[static_cast<std::size_t>(s.writes[0].field)];
      int next = first.address;
      for (const auto& wr : s.writes) {
        const auto& f = map.fields[static_cast<std::size_t>(wr.field)];
        if (f.table != first.table || f.address != next)
          b->fail("fields of one table at contiguous addresses, in address order ('" + f.name +
                  "' is not at " + std::to_string(next) + ")");
        next += mb::is_bit_table(f.table) ? 1 : mb::register_count(f.type);
      }
    } else if (auto p = n.find("pulse")) {
      s.kind = mb::StepKind::kPulse;
      p->expect_keys({"bit", "width_ms"});
      s.bit = bit(p->at("bit"));
      s.duration = get_ms(*p, "width_ms", std::chrono::milliseconds(20), 1, 10000);
    } else if (auto wt = n.find("wait")) {
      s.kind = mb::StepKind::kWaitUntil;
      wt->expect_keys({"until", "timeout_ms"});
      s.until = condition(wt->at("until"), false);
      s.duration = get_ms(*wt, "timeout_ms", std::chrono::milliseconds(1000), 1);
    } else {
      s.kind = mb::StepKind::kSleep;
      s.duration = get_ms(n, "sleep_ms", std::chrono::milliseconds(0), 0, 60000);
    }
    return s;
  }

  mb::StepList steps(const YamlNode& n) const {
    mb::StepList out;
    for (const auto& item : n.items()) out.push_back(step(item));
    return out;
  }
};

}  // namespace

mb::RegisterMap parse_register_map(const YamlNode& root) {
  expect_file_kind(root, FileKind::kRegisterMap);
  root.expect_keys({"map", "description", "transport", "axes", "fields", "bits", "roles",
                    "commands", "completion", "motion"});
  mb::RegisterMap map;
  map.name = root.get_string("map");
  map.description = root.get_string("description", "");

  if (auto t = root.find("transport")) {
    t->expect_keys({"type", "port", "baud", "parity", "data_bits", "stop_bits", "unit",
                    "response_timeout_ms", "byte_timeout_ms", "max_read_registers",
                    "max_write_registers", "inter_frame_delay_ms", "reconnect"});
    auto& tr = map.transport;
    const std::string type = t->get_string("type", "tcp");
    if (type != "tcp" && type != "rtu") t->at("type").fail("tcp or rtu");
    tr.rtu = type == "rtu";
    tr.port = get_ranged_int(*t, "port", tr.port, 1, 65535, "a TCP port");
    tr.baud = get_ranged_int(*t, "baud", tr.baud, 300, 4'000'000, "a baud rate");
    if (auto p = t->find("parity")) {
      const std::string s = p->as_string();
      if (s != "N" && s != "E" && s != "O") p->fail("N, E or O");
      tr.parity = s[0];
    }
    tr.data_bits = get_ranged_int(*t, "data_bits", tr.data_bits, 5, 8, "data bits");
    tr.stop_bits = get_ranged_int(*t, "stop_bits", tr.stop_bits, 1, 2, "stop bits");
    tr.unit = get_ranged_int(*t, "unit", tr.unit, 0, 247, "a unit id");
    tr.response_timeout = get_ms(*t, "response_timeout_ms", tr.response_timeout, 1, 60000);
    tr.byte_timeout = get_ms(*t, "byte_timeout_ms", tr.byte_timeout, 0, 60000);
    tr.limits.max_read_registers =
        get_ranged_int(*t, "max_read_registers", 125, 1, 125, "registers per read");
    tr.limits.max_write_registers =
        get_ranged_int(*t, "max_write_registers", 123, 1, 123, "registers per write");
    tr.limits.inter_frame_delay = std::chrono::milliseconds(
        get_ranged_int(*t, "inter_frame_delay_ms", 0, 0, 10000, "a delay in ms"));
    if (auto r = t->find("reconnect")) {
      r->expect_keys({"attempts", "backoff_ms", "max_backoff_ms"});
      tr.reconnect.attempts = get_ranged_int(*r, "attempts", 3, 1, 100, "connect attempts");
      tr.reconnect.first_backoff = get_ms(*r, "backoff_ms", tr.reconnect.first_backoff, 0, 60000);
      tr.reconnect.max_backoff = get_ms(*r, "max_backoff_ms", tr.reconnect.max_backoff, 0, 60000);
    }
  }

  if (auto a = root.find("axes")) {
    a->expect_keys({"addressing", "stride", "max"});
    const std::string mode = a->get_string("addressing", "unit");
    if (mode == "unit")
      map.addressing = mb::AxisAddressing::kUnitPerAxis;
    else if (mode == "stride")
      map.addressing = mb::AxisAddressing::kStride;
    else
      a->at("addressing").fail("unit (one unit id per axis) or stride (one controller)");
    map.axis_stride = get_ranged_int(*a, "stride", 0, 0, 65535, "registers between axes");
    if (map.addressing == mb::AxisAddressing::kStride && map.axis_stride == 0)
      a->fail("a positive 'stride' with addressing: stride");
    map.max_axes = get_ranged_int(*a, "max", 6, 1, 6, "an axis count");
  }

  for (const auto& [name, node] : root.at("fields").entries())
    map.fields.push_back(parse_field(name, node));
  if (map.fields.empty()) root.at("fields").fail("at least one field");

  Ctx ctx{map};
  if (auto b = root.find("bits")) {
    for (const auto& [name, node] : b->entries()) {
      node.expect_keys({"field", "bit"});
      mb::BitSpec spec;
      spec.name = name;
      spec.field = ctx.field(node.at("field"));
      const auto& f = map.fields[static_cast<std::size_t>(spec.field)];
      if (mb::is_bit_table(f.table) || f.type != mb::FieldType::kU16)
        node.at("field").fail("a u16 register field");
      spec.bit = get_ranged_int(node, "bit", 0, 0, 15, "a bit number");
      map.bits.push_back(spec);
    }
  }

  const YamlNode roles = root.at("roles");
  roles.expect_keys({"position", "alarm_code"});
  map.position_field = ctx.field(roles.at("position"));
  if (auto ac = roles.find("alarm_code")) map.alarm_code_field = ctx.field(*ac);

  const YamlNode cmds = root.at("commands");
  cmds.expect_keys({"enable", "move", "home", "stop", "reset_alarm"});
  map.move = ctx.steps(cmds.at("move"));
  if (auto c = cmds.find("enable")) map.enable = ctx.steps(*c);
  if (auto c = cmds.find("home")) map.home = ctx.steps(*c);
  if (auto c = cmds.find("stop")) map.stop = ctx.steps(*c);
  if (auto c = cmds.find("reset_alarm")) map.reset_alarm = ctx.steps(*c);

  const YamlNode comp = root.at("completion");
  comp.expect_keys({"started", "done", "fault", "start_timeout_ms", "done_timeout_ms"});
  map.completion.started = ctx.condition(comp.at("started"), true);
  map.completion.done = ctx.condition(comp.at("done"), false);
  if (auto f = comp.find("fault")) map.completion.fault = ctx.condition(*f, true);
  map.completion.start_timeout = get_ms(comp, "start_timeout_ms", map.completion.start_timeout, 1);
  map.completion.done_timeout = get_ms(comp, "done_timeout_ms", map.completion.done_timeout, 1);

  if (auto m = root.find("motion")) {
    m->expect_keys({"speed", "accel", "decel", "poll_ms", "settle_ms", "tolerance"});
    auto& mo = map.motion;
    mo.speed = m->get_double("speed", mo.speed, "a positive speed per s");
    mo.accel = m->get_double("accel", mo.accel, "a positive acceleration per s^2");
    mo.decel = m->get_double("decel", mo.decel, "a positive deceleration per s^2");
    if (!(mo.speed > 0 && mo.accel > 0 && mo.decel > 0)) m->fail("positive speed, accel and decel");
    mo.poll_interval = get_ms(*m, "poll_ms", mo.poll_interval, 1, 10000);
    mo.settle = get_ms(*m, "settle_ms", mo.settle, 0, 60000);
    mo.tolerance = m->get_double("tolerance", mo.tolerance, "a position tolerance (mm or deg)");
    if (!(mo.tolerance > 0)) m->at("tolerance").fail("a positive tolerance");
  }

  // Fields polled for conditions: those whose bits the completion rule or a wait reads.
  const auto add_status = [&map](const mb::Condition& c) {
    for (const auto& t : c.terms) {
      const int f = map.bits[static_cast<std::size_t>(t.bit)].field;
      if (std::find(map.status_fields.begin(), map.status_fields.end(), f) ==
          map.status_fields.end())
        map.status_fields.push_back(f);
    }
  };
  add_status(map.completion.started);
  add_status(map.completion.done);
  add_status(map.completion.fault);
  for (const auto* list : {&map.enable, &map.move, &map.home, &map.stop, &map.reset_alarm})
    for (const auto& s : *list) add_status(s.until);

  if (const std::string bad = map.validate(); !bad.empty()) root.fail(bad);
  return map;
}

mb::RegisterMap load_register_map_file(const std::string& path) {
  return parse_register_map(YamlNode::load_file(path));
}

std::string resolve_register_map_path(const std::string& name_or_path,
                                      const std::string& fixtures_dir) {
  const bool is_path = name_or_path.find('/') != std::string::npos ||
                       name_or_path.ends_with(".yaml") || name_or_path.ends_with(".yml");
  if (is_path) return name_or_path;
  return fixtures_dir + "/stages/" + name_or_path + ".yaml";
}

}  // namespace ypsrig::rig
