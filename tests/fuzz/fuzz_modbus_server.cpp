// The Modbus simulator's request handler (RegisterEngine), without sockets:
// the input is a sequence of requests, each [unit][pdu length][pdu bytes],
// handled in order by one engine serving the shipped sim map. Besides the
// sanitizers, it checks the handler's contract on every request:
//   - the reply echoes the function code (or sets bit 7 for an exception);
//   - an exception reply is 2 bytes;
//   - a rejected request (exception 1, 2 or 3) changes nothing: the words of
//     its address range, the LEDs and the armed faults stay as they were.
#include <cstdint>
#include <cstdlib>
#include <span>
#include <string>
#include <vector>

#include "../support/kinematic_devices.hpp"
#include "ypsrig/drivers/sim/modbus_register_engine.hpp"
#include "ypsrig/rig/config/register_map_file.hpp"

namespace {

namespace mb = ypsrig::drivers::modbus;
namespace sim = ypsrig::drivers::sim;

// Words of a rejected request's range compared before/after (bounded so a
// run stays fast; the range starts at the request's address).
constexpr int kComparedWords = 256;
constexpr int kAxes = 2;
constexpr int kLeds = 8;

const mb::RegisterMap& sim_map() {
  static const mb::RegisterMap map = ypsrig::rig::load_register_map_file(
      std::string(YPSRIG_SOURCE_DIR) + "/fixtures/stages/sim.yaml");
  return map;
}

struct Snapshot {
  std::vector<std::uint16_t> holding, coils;
  std::vector<bool> leds;
  sim::FaultPlan faults;
};

Snapshot snapshot(sim::RegisterEngine& e, sim::KinematicDevices& d, int unit, int addr) {
  Snapshot s;
  for (int i = 0; i < kComparedWords && addr + i < 65536; ++i) {
    s.holding.push_back(e.word(unit, mb::Table::kHoldingRegister, addr + i));
    s.coils.push_back(e.word(unit, mb::Table::kCoil, addr + i));
  }
  for (int i = 0; i < kLeds; ++i) s.leds.push_back(d.led(i));
  s.faults = e.faults();
  return s;
}

bool same(const sim::FaultPlan& a, const sim::FaultPlan& b) {
  return a.late_reply_ms == b.late_reply_ms && a.late_reply_count == b.late_reply_count &&
         a.exception_code == b.exception_code && a.exception_count == b.exception_count &&
         a.drop_connections == b.drop_connections;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  sim::KinematicDevices devices(kAxes, kLeds, std::chrono::milliseconds(0));
  sim::RegisterEngine engine(sim_map(), devices, 1);
  const std::span<const std::uint8_t> in(data, size);
  std::size_t at = 0;
  while (at + 2 <= in.size()) {
    const int unit = in[at];
    const std::size_t len = std::min<std::size_t>(in[at + 1], in.size() - at - 2);
    const auto pdu = in.subspan(at + 2, len);
    at += 2 + len;
    const int addr = pdu.size() >= 3 ? (pdu[1] << 8) | pdu[2] : 0;
    const Snapshot before = snapshot(engine, devices, unit, addr);
    const sim::EngineReply r = engine.handle(unit, pdu, std::chrono::steady_clock::now());
    if (r.pdu.empty()) std::abort();
    const int fc = pdu.empty() ? 0 : pdu[0];
    if ((r.pdu[0] & 0x7F) != (fc & 0x7F)) std::abort();
    if ((r.pdu[0] & 0x80) == 0) continue;
    if (r.pdu.size() != 2) std::abort();
    if (r.pdu[1] < 1 || r.pdu[1] > 3) continue;  // an injected exception (fault registers)
    const Snapshot after = snapshot(engine, devices, unit, addr);
    if (before.holding != after.holding || before.coils != after.coils || before.leds != after.leds)
      std::abort();
    // An injected exception fault counts down; a rejected request does not.
    if (before.faults.exception_count == after.faults.exception_count &&
        !same(before.faults, after.faults))
      std::abort();
  }
  return 0;
}
