// RegisterMap — a Modbus drive's register dialect as data (loaded from
// fixtures/stages/*.yaml by rig/config/register_map_file.hpp; schema in
// fixtures/README.md, "Register maps"). A new drive is a new file, not code.
//
// Units: a field's physical value = raw × scale, in mm (prismatic axes) or
// degrees (revolute axes), mm/s or deg/s for speeds, and so on; counts and
// register words never leave the drivers. Addresses are 0-based and are those
// of axis 0; see AxisAddressing for the others.
//
// Indices: steps, bits and conditions refer to fields and bits by index into
// `fields` / `bits` (resolved from names by the loader), so executing a map
// does no string lookups. A plain value type; validate() checks the indices.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/drivers/modbus/codec.hpp"
#include "ypsrig/drivers/modbus/modbus_link.hpp"

namespace ypsrig::drivers::modbus {

struct FieldSpec {
  std::string name;
  Table table = Table::kHoldingRegister;
  int address = 0;  // 0-based, axis 0
  FieldType type = FieldType::kU16;
  WireFormat format;
  double scale = 1.0;  // physical per count; a bit table field is 0/1
};

// A named bit of a register field (status words, control words).
struct BitSpec {
  std::string name;
  int field = -1;  // index into RegisterMap::fields (a u16 field)
  int bit = 0;     // 0..15
};

// Bits the simulator and the stage understand by name; any other name is
// allowed and usable in conditions.
namespace bit_role {
inline constexpr const char* kBusy = "busy";
inline constexpr const char* kInPosition = "in_position";
inline constexpr const char* kAlarm = "alarm";
inline constexpr const char* kReady = "ready";
inline constexpr const char* kHomed = "homed";
inline constexpr const char* kEnabled = "enabled";
}  // namespace bit_role

// True when every (or, with any = true, at least one) term holds.
struct Condition {
  struct Term {
    int bit = -1;  // index into RegisterMap::bits
    bool state = true;
  };
  std::vector<Term> terms;
  bool any = false;
  bool empty() const { return terms.empty(); }
};

// Where a step's value comes from.
enum class ValueSource {
  kConstant,  // `constant`, physical units of the field
  kTarget,    // the commanded axis position (mm or deg)
  kSpeed,     // the move speed (per s)
  kAccel,
  kDecel,
  kAxisNumber,  // 0-based axis index (controllers addressing axes by number)
};

struct FieldWrite {
  int field = -1;
  ValueSource source = ValueSource::kConstant;
  double constant = 0.0;
};

enum class StepKind {
  kWrite,       // one field
  kBlockWrite,  // contiguous fields of one table in one request
  kPulse,       // set a bit (read-modify-write), wait `duration`, clear it
  kWaitUntil,   // poll until `until` holds or `duration` elapses (kTimeout)
  kSleep,       // wait `duration`
};

struct Step {
  StepKind kind = StepKind::kWrite;
  std::vector<FieldWrite> writes;  // kWrite: 1, kBlockWrite: >= 1 in address order
  int bit = -1;                    // kPulse
  Condition until;                 // kWaitUntil
  std::chrono::milliseconds duration{0};
};
using StepList = std::vector<Step>;

// A move (or home) is complete after `started` has been seen once after the
// trigger (the busy/acknowledge edge; an in-position bit left over from the
// previous move must not end the next one) and then `done` holds. `fault`
// (usually any-of) aborts with the alarm.
struct CompletionRule {
  Condition started;
  Condition done;
  Condition fault;
  std::chrono::milliseconds start_timeout{500};   // the edge must come this soon
  std::chrono::milliseconds done_timeout{30000};  // plus distance / speed
};

enum class AxisAddressing {
  kUnitPerAxis,  // one drive per axis: unit id of axis i given by the rig (default unit + i)
  kStride,       // one controller: axis i's fields at address + i × axis_stride
};

struct TransportDefaults {
  bool rtu = false;
  int port = 502;    // TCP
  int baud = 19200;  // RTU
  char parity = 'E';
  int data_bits = 8;
  int stop_bits = 1;
  int unit = 1;  // unit id of axis 0
  std::chrono::milliseconds response_timeout{500};
  std::chrono::milliseconds byte_timeout{500};
  LinkLimits limits;
  ReconnectPolicy reconnect;
};

struct MotionDefaults {
  double speed = 50.0;   // per s, in the axis unit
  double accel = 500.0;  // per s²
  double decel = 500.0;
  std::chrono::milliseconds poll_interval{10};
  std::chrono::milliseconds settle{0};  // after done, before the move returns
  double tolerance = 0.05;              // |actual - target| accepted at completion (mm or deg)
};

struct RegisterMap {
  std::string name;
  std::string description;
  TransportDefaults transport;
  AxisAddressing addressing = AxisAddressing::kUnitPerAxis;
  int axis_stride = 0;
  int max_axes = 6;
  std::vector<FieldSpec> fields;
  std::vector<BitSpec> bits;
  int position_field = -1;         // actual position (required)
  int alarm_code_field = -1;       // optional
  std::vector<int> status_fields;  // fields holding bits, read once per poll
  StepList enable, move, home, stop, reset_alarm;
  CompletionRule completion;
  MotionDefaults motion;

  // Index lookups (for loaders and the simulator; not used on the hot path).
  std::optional<int> field_index(const std::string& name) const;
  std::optional<int> bit_index(const std::string& name) const;
  // Empty when consistent, else what is wrong.
  std::string validate() const;
  // Address of field f for axis i.
  int address_of(int field, int axis) const {
    return fields[static_cast<std::size_t>(field)].address +
           (addressing == AxisAddressing::kStride ? axis * axis_stride : 0);
  }
};

}  // namespace ypsrig::drivers::modbus
