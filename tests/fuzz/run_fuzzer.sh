#!/usr/bin/env bash
# run_fuzzer.sh TARGET CORPUS_DIR SECONDS — runs one libFuzzer target for a
# bounded time on a scratch copy of its seed corpus (the seeds stay as
# committed). Any crash, leak or sanitizer report fails the run.
set -euo pipefail
target=$1 corpus=$2 seconds=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp -r "$corpus"/. "$work"/ 2>/dev/null || true
"$target" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
  -artifact_prefix="$work/" "$work"
