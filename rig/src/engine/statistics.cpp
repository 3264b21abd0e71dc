#include "ypsrig/rig/engine/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ypsrig::rig::engine {

namespace {

constexpr double kP = 0.95;
constexpr std::array<double, 5> kDn = {0.0, kP / 2, kP, (1 + kP) / 2, 1.0};

}  // namespace

void StreamingStat::add(double v) {
  if (n_ == 0) min_ = max_ = v;
  min_ = std::min(min_, v);
  max_ = std::max(max_, v);
  sum_ += v;
  sumsq_ += v * v;
  ++n_;
  if (p2_) {
    p2_add(v);
    return;
  }
  samples_.push_back(v);
  if (samples_.size() > kExactSamples) start_p2();
}

void StreamingStat::start_p2() {
  std::sort(samples_.begin(), samples_.end());
  const auto n = static_cast<double>(samples_.size());
  for (std::size_t i = 0; i < 5; ++i) {
    np_[i] = 1 + kDn[i] * (n - 1);
    pos_[i] = 1 + std::llround(kDn[i] * (n - 1));
    q_[i] = samples_[static_cast<std::size_t>(pos_[i] - 1)];
  }
  samples_.clear();
  samples_.shrink_to_fit();
  p2_ = true;
}

void StreamingStat::p2_add(double x) {
  std::size_t k = 0;
  if (x < q_[0]) {
    q_[0] = x;
    k = 0;
  } else if (x >= q_[4]) {
    q_[4] = x;
    k = 3;
  } else {
    while (k < 3 && x >= q_[k + 1]) ++k;
  }
  for (std::size_t i = k + 1; i < 5; ++i) ++pos_[i];
  for (std::size_t i = 0; i < 5; ++i) np_[i] += kDn[i];
  for (std::size_t i = 1; i < 4; ++i) {
    const double d = np_[i] - static_cast<double>(pos_[i]);
    if ((d >= 1 && pos_[i + 1] - pos_[i] > 1) || (d <= -1 && pos_[i - 1] - pos_[i] < -1)) {
      const int s = d > 0 ? 1 : -1;
      const double ni = static_cast<double>(pos_[i]), nm = static_cast<double>(pos_[i - 1]),
                   npl = static_cast<double>(pos_[i + 1]);
      const double parabolic = q_[i] + s / (npl - nm) *
                                           ((ni - nm + s) * (q_[i + 1] - q_[i]) / (npl - ni) +
                                            (npl - ni - s) * (q_[i] - q_[i - 1]) / (ni - nm));
      if (q_[i - 1] < parabolic && parabolic < q_[i + 1]) {
        q_[i] = parabolic;
      } else {
        const std::size_t j = s > 0 ? i + 1 : i - 1;
        q_[i] += s * (q_[j] - q_[i]) / (static_cast<double>(pos_[j]) - ni);
      }
      pos_[i] += s;
    }
  }
}

double StreamingStat::value(procedure::Statistic s) const {
  using procedure::Statistic;
  if (s == Statistic::kCount) return static_cast<double>(n_);
  if (n_ == 0) return std::numeric_limits<double>::quiet_NaN();
  switch (s) {
    case Statistic::kMax:
      return max_;
    case Statistic::kMin:
      return min_;
    case Statistic::kMean:
      return sum_ / static_cast<double>(n_);
    case Statistic::kRms:
      return std::sqrt(sumsq_ / static_cast<double>(n_));
    case Statistic::kP95: {
      if (p2_) return q_[2];
      // Nearest-rank percentile: the smallest value with >= 95 % at or below it.
      std::vector<double> v = samples_;
      const auto k = static_cast<std::size_t>(std::ceil(kP * static_cast<double>(v.size()))) - 1;
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
      return v[k];
    }
    case Statistic::kCount:
      break;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace ypsrig::rig::engine
