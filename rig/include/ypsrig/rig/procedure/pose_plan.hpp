// Pose-plan expansion and the checks that need the rig (procedures/README.md).
//
// `expand` turns a plan into the concrete, ordered list of stage targets. It
// is deterministic: a random plan with the same seed, ranges and rig gives
// the same poses on every run (the generator is std::mt19937_64 with our own
// uniform mapping, so no library's distribution code can change the draw).
//
// The rig supplies two facts the procedure cannot know: the stage's soft
// limits (and which axes exist), and a predictor of how many LEDs the sensor
// sees at a target (the field-of-view solver, wired by the caller). Both are
// plain parameters here, so this code does not depend on the rig file loader.
//
// Errors: ConfigError at the pose's source location (list item, CSV line, or
// the plan node for grid/random). Thread-safe.
#pragma once

#include <functional>
#include <optional>
#include <utility>
#include <vector>

#include "ypsrig/drivers/stage.hpp"
#include "ypsrig/rig/procedure/procedure.hpp"

namespace ypsrig::rig::procedure {

struct StageEnvelope {
  // Per axis (index_of order): [lo, hi] in mm / rad, or nullopt when the stage lacks the axis
  // (a target must then hold that axis at 0).
  std::array<std::optional<std::pair<double, double>>, kAxisKindCount> soft_limits{};
  // Predicted number of LEDs visible at the target; empty = no FoV check.
  std::function<int(const StagePose&)> visible_leds;

  // An envelope with every axis present and these limits (tests, validate).
  static StageEnvelope unlimited();
  bool within(const StagePose& t, AxisKind* first_violation = nullptr) const;
};

// Bounds of rejection sampling: a random plan fails (ConfigError at the plan)
// when it has drawn kDrawsPerPose * count poses, when none of the first
// kProbeDraws was accepted, or when after kRateDraws fewer than one draw in
// kDrawsPerPose was accepted — so an unsatisfiable plan fails in about
// kProbeDraws field-of-view predictions whatever its count.
inline constexpr std::size_t kDrawsPerPose = 1000;
inline constexpr std::size_t kProbeDraws = 1000;
inline constexpr std::size_t kRateDraws = 100'000;

// Expands a plan; `env` clips random ranges and drives rejection sampling.
std::vector<PlannedPose> expand(const PosePlan& plan, const StageEnvelope& env, int min_leds);

// Knot spacing of a sampled track path: a contouring drive interpolates
// between its points at a few ms (PVT segments); 5 ms keeps a 100 mm/s,
// 1 Hz path's chord error far below a micrometre.
inline constexpr double kTrackKnotSeconds = 0.005;

// A track step's path as the stage follows it: knots every kTrackKnotSeconds
// (the last at the path's end) from t = 0, positions and velocities of the
// path under the raised-cosine time scaling of TrackPath::ramp_s at both
// ends (so the path starts and ends at rest; drivers::StageTrajectory). The
// path's nominal part lasts its length / speed (line, arc) or duration_s
// (Lissajous); the ramps add ramp_s in all. Axes the path does not move stay
// at its start's values (line: `from`; arc: z, yaw; Lissajous: `center`).
drivers::StageTrajectory sample_path(const TrackPath& path);

// Expands every plan in the procedure and checks each pose against the soft
// limits and the visibility requirement; returns every error found.
std::vector<ConfigError> check_against_rig(const Procedure& p, const StageEnvelope& env);

}  // namespace ypsrig::rig::procedure
