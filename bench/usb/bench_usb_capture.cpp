// Sustained capture rate and CPU use of UsbCcdArray through real libusb on the
// emulated board (umockdev ioctl handler). Run it under umockdev-wrapper, e.g.
// via bench/usb_capture_rate.sh.
//
// The emulated board has no clock here (virtual device time): it hands out a
// frame as soon as one is asked for, so the figures are what the host side
// (driver + libusb + the umockdev transport) sustains, not the TCD1304's rate
// (135 line sets/s at 2 MHz). "host thread" CPU is the capturing thread
// (driver, libusb, frame checks); "process" adds umockdev's worker thread,
// which plays the device.
//
// Usage: bench_usb_capture [seconds-per-case (default 2)]
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "umockdev_board.hpp"
#include "ypsrig/drivers/sim/usb_board_emulator.hpp"
#include "ypsrig/drivers/usb/usb_ccd_array.hpp"

namespace {

using namespace ypsrig;
using namespace ypsrig::drivers;
using Wall = std::chrono::steady_clock;

double cpu_seconds(int who) {
  rusage u{};
  getrusage(who, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

struct Figures {
  long sets = 0;
  double wall_s = 0, thread_cpu_s = 0, process_cpu_s = 0;
  int max_in_flight = 0;
};

// mode: 0 = triggered capture() per set, else streaming with `transfers` in flight.
bool run_case(int transfers, bool stream, double seconds, Figures& f) {
  sim::UsbBoardConfig cfg;
  sim::UsbBoardEmulator board(cfg, sim::test_pattern_renderer(cfg.elements_per_line, cfg.adc_bits));
  emulation::EmulatedUsbBus bus;
  bus.add_board(board, usb::kDefaultVid, usb::kDefaultPid);
  SteadyClock clock;
  UsbCcdArrayOptions o;
  o.stream_transfers = transfers;
  auto ccd = std::make_unique<UsbCcdArray>(o, clock);
  if (auto r = ccd->configure(); !r) {
    std::fprintf(stderr, "configure: %s\n", r.error().describe().c_str());
    return false;
  }
  if (!ccd->activate()) return false;
  if (stream && !ccd->start_stream()) return false;
  const auto timeout = std::chrono::milliseconds(500);
  const double t0 = cpu_seconds(RUSAGE_THREAD), p0 = cpu_seconds(RUSAGE_SELF);
  const auto w0 = Wall::now();
  const auto until = w0 + std::chrono::duration<double>(seconds);
  while (Wall::now() < until) {
    auto s = stream ? ccd->next(timeout) : ccd->capture(timeout);
    if (!s) {
      std::fprintf(stderr, "capture: %s\n", s.error().describe().c_str());
      return false;
    }
    ++f.sets;
  }
  f.wall_s = std::chrono::duration<double>(Wall::now() - w0).count();
  f.thread_cpu_s = cpu_seconds(RUSAGE_THREAD) - t0;
  f.process_cpu_s = cpu_seconds(RUSAGE_SELF) - p0;
  f.max_in_flight = bus.counters().max_pending_bulk;
  if (stream) static_cast<void>(ccd->stop_stream());
  static_cast<void>(ccd->deactivate());
  ccd.reset();
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (!emulation::EmulatedUsbBus::in_mock_environment()) {
    std::fprintf(stderr, "run under umockdev-wrapper (see bench/usb_capture_rate.sh)\n");
    return 77;
  }
  const double seconds = argc > 1 ? std::atof(argv[1]) : 2.0;
  const std::size_t frame_bytes = usb::FrameGeometry{3, 3694, usb::kHeaderBytes}.frame_bytes();
  std::printf("frame: 3 units x 3694 elements, %zu bytes; %.1f s per case\n", frame_bytes, seconds);
  std::printf("%-22s %10s %9s %12s %12s %9s\n", "mode", "sets/s", "MB/s", "host-cpu %",
              "proc-cpu %", "in flight");
  struct Case {
    const char* name;
    int transfers;
    bool stream;
  };
  const Case cases[] = {{"capture (triggered)", 1, false},
                        {"stream, 1 in flight", 1, true},
                        {"stream, 3 in flight", 3, true},
                        {"stream, 4 in flight", 4, true},
                        {"stream, 8 in flight", 8, true}};
  for (const Case& c : cases) {
    Figures f;
    if (!run_case(c.transfers, c.stream, seconds, f)) return 1;
    const double rate = static_cast<double>(f.sets) / f.wall_s;
    std::printf("%-22s %10.0f %9.1f %12.0f %12.0f %9d\n", c.name, rate,
                rate * static_cast<double>(frame_bytes) / 1e6, 100.0 * f.thread_cpu_s / f.wall_s,
                100.0 * f.process_cpu_s / f.wall_s, f.max_in_flight);
  }
  return 0;
}
