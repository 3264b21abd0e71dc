// Modbus on loopback: round-trip time of one request and the poll rate a
// ModbusStage achieves, against the simulator server in the same process.
//   bench_modbus [--benchmark_min_time=1]
#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>

#include "../tests/support/kinematic_devices.hpp"
#include "ypsrig/drivers/modbus/modbus_link.hpp"
#include "ypsrig/drivers/modbus/modbus_stage.hpp"
#include "ypsrig/drivers/sim/modbus_sim_server.hpp"
#include "ypsrig/rig/config/register_map_file.hpp"

namespace mb = ypsrig::drivers::modbus;
namespace sim = ypsrig::drivers::sim;

namespace {

struct Fixture {
  explicit Fixture(int axes)
      // The source tree from this file's path (CMake compiles with absolute paths).
      : map(ypsrig::rig::load_register_map_file(
            (std::filesystem::path(__FILE__).parent_path().parent_path() /
             "fixtures/stages/sim.yaml")
                .string())),
        devices(axes, 8),
        server(map, devices, sim::ServerOptions{}) {
    if (!server.start()) throw std::runtime_error("server did not start");
  }
  mb::LinkConfig link() const {
    mb::LinkConfig c;
    c.endpoint = mb::TcpEndpoint{"127.0.0.1", server.port()};
    c.device = "bench";
    return c;
  }
  mb::RegisterMap map;
  sim::KinematicDevices devices;
  sim::ModbusSimServer server;
};

void BM_ReadHoldingRegisters(benchmark::State& state) {
  Fixture f(1);
  mb::ModbusLink link(f.link());
  if (!link.connect()) state.SkipWithError("connect");
  const int count = static_cast<int>(state.range(0));
  for (auto _ : state) {
    auto r = link.read_registers(mb::Table::kHoldingRegister, 1, 0, count);
    if (!r) state.SkipWithError(r.error().describe().c_str());
    benchmark::DoNotOptimize(r);
  }
  state.counters["round_trips_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ReadHoldingRegisters)->Arg(1)->Arg(16)->Arg(125)->UseRealTime();

void BM_WriteCoil(benchmark::State& state) {
  Fixture f(1);
  mb::ModbusLink link(f.link());
  if (!link.connect()) state.SkipWithError("connect");
  bool on = false;
  for (auto _ : state) {
    on = !on;
    auto r = link.write_bits(1, 0, {on});
    if (!r) state.SkipWithError(r.error().describe().c_str());
  }
  state.counters["round_trips_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_WriteCoil)->UseRealTime();

// One Stage::poll() of N axes (sim map: one read per axis).
void BM_StagePoll(benchmark::State& state) {
  const int axes = static_cast<int>(state.range(0));
  Fixture f(axes);
  ypsrig::drivers::SteadyClock clock;
  mb::ModbusStageConfig c;
  c.map = f.map;
  c.link = mb::link_config_for(f.map, mb::TcpEndpoint{"127.0.0.1", f.server.port()}, "stage");
  const ypsrig::drivers::AxisKind all[] = {
      ypsrig::drivers::AxisKind::kX,     ypsrig::drivers::AxisKind::kY,
      ypsrig::drivers::AxisKind::kZ,     ypsrig::drivers::AxisKind::kYaw,
      ypsrig::drivers::AxisKind::kPitch, ypsrig::drivers::AxisKind::kRoll};
  for (int i = 0; i < axes; ++i) {
    c.axes.push_back(all[i]);
    c.soft_limits.range[all[i]] = ypsrig::drivers::AxisRange{-100, 100};
  }
  mb::ModbusStage stage(c, clock);
  if (!stage.configure()) state.SkipWithError("configure");
  for (auto _ : state) {
    auto st = stage.poll();
    if (!st) state.SkipWithError(st.error().describe().c_str());
    benchmark::DoNotOptimize(st);
  }
  state.counters["polls_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_StagePoll)->Arg(1)->Arg(4)->Arg(6)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
