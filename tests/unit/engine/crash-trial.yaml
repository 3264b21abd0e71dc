# A short run for the crash-and-resume trials (tests/unit/engine/
# test_resume_crash.cpp, scripts/crash-trials): poses in setup (register) and
# in main (measure with repeats), steps without poses around them (check,
# wait) and a teardown that still touches the rig (check, home), so that a
# kill -9 at a random moment can land in setup, on a pose, between steps or
# in teardown. On fixtures/rigs/sim.yaml, measuring with
# crash-trial-calibration.yaml (--calibration), it PASSes in ~0.4 s of CPU.
procedure: crash-trial
version: 1
description: Short run with every step kind, for crash-and-resume trials.
requires: {sensor: yps, min_leds: 3}

setup:
  - name: home
    home: all
  - check:
      name: setup-check
      limits:
        dark_level_counts: {max: 2000}
        leds_seen: {min: 3}
  - register:
      name: registration
      poses: {grid: {x: [-150, 150], y: [-150, 150], z: [40], yaw_deg: [-120, 120]}}
      min_rotation_deg: 90
      limits:
        registration_rms_mm: {max: 1.0}

main:
  - name: settle
    wait: 0.5
  - measure:
      name: accuracy
      poses: {list: [[-50, 20, 60, 30], [60, -40, 120, -45]]}
      repeat: 2
      limits:
        point_error_mm: {max: 3.0}
        position_error_mm: {max: 3.0}
        point_repeatability_mm: {max: 1.0}

teardown:
  - check:
      name: teardown-check
      limits:
        leds_seen: {min: 3}
  - name: park
    home: all
