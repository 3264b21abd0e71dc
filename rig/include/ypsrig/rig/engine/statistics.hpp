// Streaming reduction of a measurement's samples (max, min, mean, rms, p95,
// count) in bounded memory, so a 10 000-pose run does not grow with its
// poses. Exact for every statistic while at most kExactSamples samples were
// added; beyond that p95 continues as a P² estimate (Jain & Chlamtac 1985)
// started from the exact samples' quantiles, and the samples are dropped.
// The other statistics stay exact (running sums). Thread-compatible.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "ypsrig/rig/procedure/procedure.hpp"

namespace ypsrig::rig::engine {

class StreamingStat {
 public:
  static constexpr std::size_t kExactSamples = 2048;

  void add(double v);
  // NaN when no sample was added (count: 0). p95: nearest rank while exact.
  double value(procedure::Statistic s) const;
  std::size_t count() const { return n_; }
  bool exact() const { return !p2_; }

 private:
  void start_p2();
  void p2_add(double v);

  std::size_t n_ = 0;
  double sum_ = 0, sumsq_ = 0, min_ = 0, max_ = 0;
  std::vector<double> samples_;  // while exact
  bool p2_ = false;
  std::array<double, 5> q_{}, np_{};  // marker heights and desired positions
  std::array<long long, 5> pos_{};    // marker positions (1-based)
};

}  // namespace ypsrig::rig::engine
