#include "ypsrig/solver/tour.hpp"

#include <algorithm>
#include <cassert>
#include <cstdint>
#include <limits>
#include <numeric>

namespace ypsrig::solver {

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
// A move is taken only if it gains more than this (s): rounding noise must
// not make the local searches cycle.
constexpr double kMinGain = 1e-12;

// Node of the pose at position i of `order`; position -1 is the start.
std::size_t node(const std::vector<std::size_t>& order, std::ptrdiff_t i) {
  return i < 0 ? 0 : order[static_cast<std::size_t>(i)] + 1;
}

}  // namespace

double path_cost(const TourProblem& p, const std::vector<std::size_t>& order) {
  assert(order.size() == p.n);
  double c = 0;
  std::size_t prev = 0;
  for (std::size_t k : order) {
    c += p.at(prev, k + 1);
    prev = k + 1;
  }
  return c;
}

std::vector<std::size_t> nearest_neighbour_order(const TourProblem& p) {
  std::vector<std::size_t> order;
  std::vector<bool> used(p.n, false);
  std::size_t at = 0;
  for (std::size_t step = 0; step < p.n; ++step) {
    std::size_t best = p.n;
    double best_c = kInfinity;
    for (std::size_t k = 0; k < p.n; ++k)
      if (!used[k] && p.at(at, k + 1) < best_c) {
        best_c = p.at(at, k + 1);
        best = k;
      }
    used[best] = true;
    order.push_back(best);
    at = best + 1;
  }
  return order;
}

bool improve_two_opt(const TourProblem& p, std::vector<std::size_t>& order) {
  const auto n = static_cast<std::ptrdiff_t>(order.size());
  bool any = false;
  for (bool again = true; again;) {
    again = false;
    // Reverse positions i..j: edges (i-1, i) and (j, j+1) become (i-1, j)
    // and (i, j+1); the path's open end has no edge after it.
    for (std::ptrdiff_t i = 0; i + 1 < n; ++i) {
      const std::size_t a = node(order, i - 1), b = node(order, i);
      for (std::ptrdiff_t j = i + 1; j < n; ++j) {
        const std::size_t c = node(order, j);
        double before = p.at(a, b), after = p.at(a, c);
        if (j + 1 < n) {
          const std::size_t d = node(order, j + 1);
          before += p.at(c, d);
          after += p.at(b, d);
        }
        if (before - after > kMinGain) {
          std::reverse(order.begin() + i, order.begin() + j + 1);
          again = any = true;
          break;
        }
      }
      if (again) break;
    }
  }
  return any;
}

bool improve_or_opt(const TourProblem& p, std::vector<std::size_t>& order) {
  const auto n = static_cast<std::ptrdiff_t>(order.size());
  bool any = false;
  auto cost = [&](std::size_t u, std::size_t v) { return p.at(u, v); };
  for (bool again = true; again;) {
    again = false;
    for (std::ptrdiff_t len = 1; len <= 3 && !again; ++len) {
      for (std::ptrdiff_t i = 0; i + len <= n && !again; ++i) {
        // Segment positions i..i+len-1, between a (before) and d (after, may be none).
        const std::size_t a = node(order, i - 1), s0 = node(order, i),
                          s1 = node(order, i + len - 1);
        const bool has_d = i + len < n;
        const std::size_t d = has_d ? node(order, i + len) : 0;
        const double removed = cost(a, s0) + (has_d ? cost(s1, d) - cost(a, d) : 0.0);
        // Insert between positions k-1 and k of the path without the segment
        // (k in 0..n-len; position -1 = start, n-len = the open end).
        std::vector<std::size_t> rest;
        rest.reserve(order.size());
        for (std::ptrdiff_t q = 0; q < n; ++q)
          if (q < i || q >= i + len) rest.push_back(order[static_cast<std::size_t>(q)]);
        const auto m = static_cast<std::ptrdiff_t>(rest.size());
        for (std::ptrdiff_t k = 0; k <= m && !again; ++k) {
          if (k == i) continue;  // where it came from
          const std::size_t u = node(rest, k - 1);
          const bool has_v = k < m;
          const std::size_t v = has_v ? node(rest, k) : 0;
          const double base = has_v ? cost(u, v) : 0.0;
          for (bool reversed : {false, true}) {
            const std::size_t first = reversed ? s1 : s0, last = reversed ? s0 : s1;
            const double added = cost(u, first) + (has_v ? cost(last, v) : 0.0) - base;
            if (removed - added > kMinGain) {
              std::vector<std::size_t> seg(order.begin() + i, order.begin() + i + len);
              if (reversed) std::reverse(seg.begin(), seg.end());
              rest.insert(rest.begin() + k, seg.begin(), seg.end());
              order = std::move(rest);
              again = any = true;
              break;
            }
          }
        }
      }
    }
  }
  return any;
}

std::vector<std::size_t> exact_order(const TourProblem& p) {
  assert(p.n <= kExactTourMax);
  const std::size_t n = p.n;
  if (n == 0) return {};
  const std::size_t full = (std::size_t{1} << n) - 1;
  // best[S][k]: cheapest path from the start through set S ending at pose k (in S).
  std::vector<double> best((full + 1) * n, kInfinity);
  std::vector<std::uint8_t> from((full + 1) * n, 0);
  for (std::size_t k = 0; k < n; ++k) best[(std::size_t{1} << k) * n + k] = p.at(0, k + 1);
  for (std::size_t S = 1; S <= full; ++S)
    for (std::size_t k = 0; k < n; ++k) {
      if (!(S & (std::size_t{1} << k))) continue;
      const double c = best[S * n + k];
      if (c == kInfinity) continue;
      for (std::size_t j = 0; j < n; ++j) {
        if (S & (std::size_t{1} << j)) continue;
        const std::size_t T = S | (std::size_t{1} << j);
        const double cj = c + p.at(k + 1, j + 1);
        if (cj < best[T * n + j]) {
          best[T * n + j] = cj;
          from[T * n + j] = static_cast<std::uint8_t>(k);
        }
      }
    }
  std::size_t last = 0;
  for (std::size_t k = 1; k < n; ++k)
    if (best[full * n + k] < best[full * n + last]) last = k;
  std::vector<std::size_t> order(n);
  std::size_t S = full;
  for (std::size_t pos = n; pos-- > 0;) {
    order[pos] = last;
    const std::size_t prev = from[S * n + last];
    S &= ~(std::size_t{1} << last);
    last = prev;
  }
  return order;
}

std::vector<std::size_t> order_tour(const TourProblem& p) {
  if (p.n <= kExactTourMax) return exact_order(p);
  std::vector<std::size_t> drawn(p.n);
  std::iota(drawn.begin(), drawn.end(), std::size_t{0});
  std::vector<std::size_t> best;
  double best_c = kInfinity;
  for (auto order : {nearest_neighbour_order(p), drawn}) {
    // Alternate until both neighbourhoods are exhausted.
    for (;;) {
      const bool reversed = improve_two_opt(p, order);
      const bool moved = improve_or_opt(p, order);
      if (!reversed && !moved) break;
    }
    const double c = path_cost(p, order);
    if (c < best_c) {
      best_c = c;
      best = std::move(order);
    }
  }
  return best;
}

double tour_lower_bound(const TourProblem& p) {
  if (p.n <= kExactTourMax) return path_cost(p, exact_order(p));
  // Prim's minimum spanning tree over the n+1 nodes.
  const std::size_t m = p.n + 1;
  std::vector<double> d(m, kInfinity);
  std::vector<bool> in(m, false);
  d[0] = 0;
  double total = 0;
  for (std::size_t step = 0; step < m; ++step) {
    std::size_t u = m;
    for (std::size_t v = 0; v < m; ++v)
      if (!in[v] && (u == m || d[v] < d[u])) u = v;
    in[u] = true;
    total += d[u];
    for (std::size_t v = 0; v < m; ++v)
      if (!in[v]) d[v] = std::min(d[v], p.at(u, v));
  }
  return total;
}

}  // namespace ypsrig::solver
