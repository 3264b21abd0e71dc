#!/usr/bin/env bash
# run_fuzzer.sh TARGET CORPUS_DIR SECONDS [SEED [ARTIFACT_DIR]] — runs one libFuzzer target
# for a bounded time on a scratch copy of its seed corpus (the seeds stay as
# committed), with a fixed -seed (default 1; 0 = libFuzzer picks one) so that
# a CI run can be repeated. Any crash, leak or sanitizer report fails the run;
# the input that caused it is kept in ARTIFACT_DIR (default: the current
# directory) as crash-*, leak-*, timeout-* or oom-*.
set -euo pipefail
target=$1 corpus=$2 seconds=$3 seed=${4:-1} artifacts=${5:-.}
mkdir -p "$artifacts"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp -r "$corpus"/. "$work"/ 2>/dev/null || true
"$target" -max_total_time="$seconds" -seed="$seed" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
  -artifact_prefix="$artifacts/" "$work"
