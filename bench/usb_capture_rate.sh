#!/usr/bin/env bash
# Sustained capture rate and CPU use of the libusb driver on the emulated USB
# board (bench/usb/bench_usb_capture.cpp), under umockdev-wrapper.
# Usage: bench/usb_capture_rate.sh [build-dir (default build)] [seconds per case (default 2)]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
seconds=${2:-2}
exe="$build/tests/usb/bench_usb_capture"
command -v umockdev-wrapper >/dev/null || { echo "umockdev-wrapper not found (scripts/setup installs umockdev)"; exit 77; }
[ -x "$exe" ] || cmake --build "$build" --target bench_usb_capture
ASAN_OPTIONS=verify_asan_link_order=0 umockdev-wrapper "$exe" "$seconds"
