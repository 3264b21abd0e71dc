// station_tours — what the pose steps of a run would cost in stage travel if
// their poses were visited in one tour instead of one tour per step (issue
// 19's station time, for a decision on the target): reads the commanded
// poses of the last run in a journal (exactly the poses the run visited) and
// the rig's motion model (rig_factory.hpp, stage_motion), and prints:
//   - per step: travel + settle of its tour from where the previous step
//     ended (order_tour: the exact optimum up to 13 poses), as the run plans;
//   - all of those poses in ONE tour from the first step's start (order_tour
//     heuristic: an achievable figure, with its spanning-tree lower bound).
// Repeats of a pose are visited once in the tour (they cost settle only).
// Captures, home and park are not in these figures: they do not depend on
// the order.
//
// Usage: station_tours JOURNAL [RIG]   (RIG default fixtures/rigs/sim.yaml)
// bench/station_time.sh runs it on its acceptance run.
#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/rig_factory.hpp"
#include "ypsrig/solver/tour.hpp"

namespace {

namespace rig = ypsrig::rig;
namespace solver = ypsrig::solver;
using Pose = std::vector<double>;

// Travel + settle of the tour the run plans for `poses` from `start`.
double tour_s(const solver::StageMotion& m, const Pose& start, const std::vector<Pose>& poses) {
  const solver::TourProblem p{poses.size(), m.travel_matrix(start, poses)};
  return solver::path_cost(p, solver::order_tour(p));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3) {
    std::fprintf(stderr, "usage: station_tours JOURNAL [RIG]\n");
    return 2;
  }
  const std::string rig_path =
      argc == 3 ? argv[2] : std::string(YPSRIG_SOURCE_DIR) + "/fixtures/rigs/sim.yaml";
  try {
    const auto desc = rig::load_rig_file(rig_path);
    const auto motion = rig::stage_motion(desc);
    if (motion.axes.empty()) {
      std::fprintf(stderr, "%s: the rig has no motion model\n", rig_path.c_str());
      return 1;
    }
    auto j = rig::journal::Journal::open_read_only(argv[1]);
    if (!j) throw std::runtime_error(j.error().describe());
    const auto runs = j->runs();
    if (!runs || runs->empty()) throw std::runtime_error(std::string(argv[1]) + ": no run");
    const auto run = runs->back().id;
    auto steps = j->steps(run);
    if (!steps) throw std::runtime_error(steps.error().describe());
    std::stable_sort(steps->begin(), steps->end(),
                     [](const auto& a, const auto& b) { return a.started_ns < b.started_ns; });

    Pose start(motion.axes.size(), 0.0);
    for (std::size_t a = 0; a < start.size(); ++a) start[a] = desc.stage.home.values[a];
    Pose at = start;
    std::vector<Pose> all;
    double per_step = 0;
    std::printf("run %lld of %s\n", static_cast<long long>(run), argv[1]);
    for (const auto& s : *steps) {
      const auto poses = j->poses(run, s.step, s.attempt);
      if (!poses) throw std::runtime_error(poses.error().describe());
      std::vector<Pose> distinct;
      for (const auto& p : *poses) {
        Pose q(p.commanded.values.begin(), p.commanded.values.end());
        bool seen = false;
        for (const auto& d : distinct) seen = seen || d == q;
        if (!seen) distinct.push_back(q);
      }
      if (distinct.empty()) continue;
      const double t = tour_s(motion, at, distinct);
      std::printf("  %-16s %3zu poses (%3zu distinct): travel + settle %7.2f s\n", s.step.c_str(),
                  poses->size(), distinct.size(), t);
      per_step += t;
      // Where the run's tour ended (pose records are numbered in visit order).
      at = Pose(poses->back().commanded.values.begin(), poses->back().commanded.values.end());
      all.insert(all.end(), distinct.begin(), distinct.end());
    }
    if (all.empty()) throw std::runtime_error("the run visited no pose");
    const solver::TourProblem merged{all.size(), motion.travel_matrix(start, all)};
    const double one = solver::path_cost(merged, solver::order_tour(merged));
    std::printf("one tour per step:   travel + settle %7.2f s\n", per_step);
    std::printf("one tour of all %zu:  travel + settle %7.2f s (heuristic; spanning-tree bound "
                "%.2f s): %.2f s less\n",
                all.size(), one, solver::tour_lower_bound(merged), per_step - one);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "station_tours: %s\n", e.what());
    return 1;
  }
  return 0;
}
