// Clock — injected wherever code waits or stamps time, so that tests run on
// simulated time and never sleep for real time they could simulate.
//
// Time is a monotonic std::chrono::nanoseconds since the clock's own epoch
// (not wall-clock time; records take their wall time elsewhere).
// Thread safety: both implementations may be used from several threads.
#pragma once

#include <atomic>
#include <chrono>

namespace ypsrig::drivers {

using Nanoseconds = std::chrono::nanoseconds;

class Clock {
 public:
  virtual ~Clock() = default;
  // Monotonic time since this clock's epoch.
  virtual Nanoseconds now() const = 0;
  // Returns after `d` of this clock's time has passed (d <= 0: at once).
  virtual void sleep_for(Nanoseconds d) = 0;
};

// Real time: std::chrono::steady_clock, epoch at construction.
class SteadyClock final : public Clock {
 public:
  SteadyClock();
  Nanoseconds now() const override;
  void sleep_for(Nanoseconds d) override;

 private:
  std::chrono::steady_clock::time_point epoch_;
};

// Simulated time. It starts at 0 and advances only when someone waits on it
// (sleep_for) or calls advance(); sim devices wait on it for integration,
// readout and timeouts. `scale` is real seconds per simulated second:
// 0 = instant (tests), 1 = real time (demos), 0.1 = ten times faster.
// Several threads sleeping at once each advance the time by their own wait
// (simulated time stays monotonic, waits do not overlap).
class SimClock final : public Clock {
 public:
  explicit SimClock(double scale = 0.0);
  Nanoseconds now() const override;
  void sleep_for(Nanoseconds d) override;
  // Moves simulated time forward without any real wait. Precondition: d >= 0.
  void advance(Nanoseconds d);
  double scale() const { return scale_; }

 private:
  double scale_;
  std::atomic<Nanoseconds::rep> now_ns_{0};
};

}  // namespace ypsrig::drivers
