#include "ypsrig/drivers/clock.hpp"

#include <cassert>
#include <thread>

namespace ypsrig::drivers {

SteadyClock::SteadyClock() : epoch_(std::chrono::steady_clock::now()) {}

Nanoseconds SteadyClock::now() const {
  return std::chrono::duration_cast<Nanoseconds>(std::chrono::steady_clock::now() - epoch_);
}

void SteadyClock::sleep_for(Nanoseconds d) {
  if (d > Nanoseconds::zero()) std::this_thread::sleep_for(d);
}

SimClock::SimClock(double scale) : scale_(scale < 0 ? 0 : scale) {}

Nanoseconds SimClock::now() const {
  return Nanoseconds(now_ns_.load());
}

void SimClock::sleep_for(Nanoseconds d) {
  if (d <= Nanoseconds::zero()) return;
  if (scale_ > 0)
    std::this_thread::sleep_for(
        std::chrono::duration<double, std::nano>(double(d.count()) * scale_));
  now_ns_.fetch_add(d.count());
}

void SimClock::advance(Nanoseconds d) {
  assert(d >= Nanoseconds::zero());
  now_ns_.fetch_add(d.count());
}

}  // namespace ypsrig::drivers
