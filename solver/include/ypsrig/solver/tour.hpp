// Tour ordering: the order in which to visit n poses, starting where the
// stage is, for the least total travel time (an open path: no return).
//
// The problem is a symmetric cost matrix over n+1 nodes, node 0 the start
// (row-major, StageMotion::travel_matrix); an order is a permutation of the
// pose indices 0..n-1 (= nodes 1..n). Costs must be >= 0; the triangle
// inequality is not required for correctness, only for the quality of the
// bounds' tightness.
//
// order_tour: exact (Held–Karp dynamic programme) for n <= kExactTourMax;
// beyond, the best of nearest-neighbour and the drawn order, each improved by
// 2-opt and Or-opt moves until neither finds a gain (2-opt-optimal and
// Or-opt-optimal). Never worse than the drawn order 0..n-1.
// tour_lower_bound: the exact optimum for n <= kExactTourMax, else the weight
// of a minimum spanning tree over the n+1 nodes (every open path from node 0
// is a spanning tree, so no path is shorter).
//
// All functions are pure, deterministic and thread-safe. Preconditions
// (programming errors): cost.size() == (n+1)², order a permutation of 0..n-1.
#pragma once

#include <cstddef>
#include <vector>

namespace ypsrig::solver {

inline constexpr std::size_t kExactTourMax = 13;

struct TourProblem {
  std::size_t n = 0;         // poses
  std::vector<double> cost;  // (n+1)×(n+1), node 0 = start
  double at(std::size_t i, std::size_t j) const { return cost[i * (n + 1) + j]; }
};

// Total cost of visiting the poses in `order` from the start.
double path_cost(const TourProblem& p, const std::vector<std::size_t>& order);

// Greedy: from the start, always the cheapest unvisited pose (ties: lowest index).
std::vector<std::size_t> nearest_neighbour_order(const TourProblem& p);
// Applies improving segment reversals until none is left; true if any was made.
bool improve_two_opt(const TourProblem& p, std::vector<std::size_t>& order);
// Applies improving moves of segments of 1..3 poses (either direction) to
// another place until none is left; true if any was made.
bool improve_or_opt(const TourProblem& p, std::vector<std::size_t>& order);
// The optimal order by Held–Karp. Precondition: n <= kExactTourMax.
std::vector<std::size_t> exact_order(const TourProblem& p);

std::vector<std::size_t> order_tour(const TourProblem& p);
double tour_lower_bound(const TourProblem& p);

}  // namespace ypsrig::solver
