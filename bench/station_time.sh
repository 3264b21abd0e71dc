#!/usr/bin/env bash
# Station time per unit on the simulated rig (issue 19): runs
# procedures/calibration.yaml then procedures/acceptance.yaml on
# fixtures/rigs/sim.yaml (as scripts/demo does) and prints, per pose step,
# the achieved station time on the rig's clock against the printed lower
# bound (optimal-tour travel + settle + captures), and each run's total.
# The simulated clock measures it: the figures do not depend on the load.
# Usage: bench/station_time.sh [BUILD_DIR]   (default build/default)
#
# Then bench/station_tours: the same run's poses in one tour per step (as
# run) against all of them in one tour (what merging the steps would buy).
#
# Measured 2026-12-18 (simulated clock: any machine gives these figures):
#   acceptance 82.79 s per unit (was 110.7 s in drawn order: 1.34x faster;
#   84.07 s before the park skipped its needless homing):
#     registration  31.77 s, lower bound 31.74 s (ratio 1.001; drawn travel 33.34 s)
#     accuracy-low  21.39 s, lower bound 21.33 s (ratio 1.003; drawn travel 31.74 s)
#     accuracy-high 20.61 s, lower bound 20.55 s (ratio 1.003; drawn travel 33.77 s)
#     repeatability  3.70 s, lower bound  3.54 s (ratio 1.045)
#     + home 2.2 s, checks 0.25 s, park 2.9 s (a move: every axis was referenced)
#   calibration 104.96 s (calibration step 96.55 s, bound 91.45 s; park 6.2 s)
#   station_tours: one tour per step 73.40 s of travel + settle (as the run);
#   all 33 poses in one tour 56.86 s (spanning-tree bound 51.98 s).
# The issue's target (<= 55 s) is below the sum of the steps' lower bounds
# (77.2 s): the registration grid's 12 poses are each >= 300 mm apart on x
# or y (3.3 s per move at 100 mm/s) or 120 deg in yaw, so no order of the
# same poses reaches it on this stage. Even one tour of every step's poses
# (>= 52 s of travel + settle) plus the captures (3.8 s) and the park is
# above 55 s.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build/default}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
common=(--rig "$here/fixtures/rigs/sim.yaml" --serial YPS-000001 --station bench --out "$out")
for p in calibration acceptance; do
  extra=()
  [ "$p" = acceptance ] && extra=(--calibration "$out/calibration.yaml")
  echo "== $p"
  "$build/rig/ypsrig" run "$here/procedures/$p.yaml" "${common[@]}" "${extra[@]}" |
    grep -E "station time|: (PASS|FAIL)"
done
echo "== one tour per step against one tour of all the acceptance run's poses"
"$build/bench/station_tours" "$out/journal.db" "$here/fixtures/rigs/sim.yaml"
