#!/usr/bin/env bash
# Time from SIGINT/SIGTERM to the safe state of `ypsrig run`, as the hardware
# sees it: N trials of each case of tests/signals (signal during a move and
# during a capture; the stage and LEDs are Modbus devices of `ypsrig sim
# serve --events`, which timestamps the stop command and the LED writes),
# then min / median / p95 / max per case against the 200 ms target.
# Usage: bench/signal_to_safe.sh [build-dir (default build/default)] [N (default 10)]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/default}
n=${2:-10}
exe="$build/tests/signals/test_signals"
[ -x "$exe" ] || cmake --build "$build" --target test_signals ypsrig
out=$(mktemp)
trap 'rm -f "$out"' EXIT
"$exe" --gtest_repeat="$n" --gtest_brief=1 | tee "$out" | grep -v '^signal_to_safe' || true
grep -q '^signal_to_safe' "$out" || { echo "no trial reported a time"; exit 1; }
echo "signal -> safe state (stop command received and every LED off), ms, $n trials per case:"
grep '^signal_to_safe' "$out" | awk '
  { split($2, p, "="); split($3, s, "="); split($4, t, "=");
    k = p[2] " " s[2]; v[k, ++c[k]] = t[2] + 0 }
  END {
    printf "  %-16s %6s %8s %8s %8s %8s\n", "case", "n", "min", "median", "p95", "max"
    worst = 0
    for (k in c) {
      m = c[k]
      for (i = 1; i <= m; ++i) a[i] = v[k, i]
      for (i = 2; i <= m; ++i) { x = a[i]; j = i - 1; while (j > 0 && a[j] > x) { a[j + 1] = a[j]; --j } a[j + 1] = x }
      p95 = a[int(0.95 * (m - 1)) + 1]
      med = (m % 2) ? a[(m + 1) / 2] : (a[m / 2] + a[m / 2 + 1]) / 2
      printf "  %-16s %6d %8.1f %8.1f %8.1f %8.1f\n", k, m, a[1], med, p95, a[m]
      if (a[m] > worst) worst = a[m]
    }
    printf "  worst %.1f ms; target <= 200 ms: %s\n", worst, worst <= 200 ? "met" : "NOT met"
  }'
