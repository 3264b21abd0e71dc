# Nightly regression of the whole chain on the simulated rig (or a golden
# unit on a real one): calibrate in setup — the result replaces the sensor
# model for the rest of the run, no file is written — then a short accuracy
# check on poses disjoint from the calibration set. A change in the drivers,
# the line-image finder, the solver or the sequencer that degrades accuracy
# makes it FAIL. `ctest -L nightly` runs it through the protocol-level
# simulators (real libmodbus and libusb in `ypsrig run`; README.md, "Nightly
# regression"; tests/protocol/test_nightly_regression.cpp).
procedure: yps-nightly-regression
version: 1
description: Calibrate, then point and pose accuracy on a few poses, in one run.
requires: {sensor: yps, min_leds: 3}

setup:
  - name: home
    home: all
    timeout_s: 300
  - calibrate:
      name: calibration
      poses: {grid: {x: [-150, 150], y: [0], z: [0, 90, 180], yaw_deg: [-120, 0, 120]}}
      model: physical
      limits:
        calibration_rms_px: {max: 0.5}

main:
  - measure:
      name: accuracy
      poses: {random: {count: 6, seed: 11, inside: field_of_view,
                       x: [-200, 200], y: [-200, 200], z: [0, 180], yaw_deg: [-170, 170]}}
      limits:
        point_error_mm: {max: 3.0, marginal: 1.0, rule: guarded, guard_band: 1, inconclusive: retest}
        position_error_mm: {max: 3.0, marginal: 1.0, rule: guarded, guard_band: 1, inconclusive: retest}
        attitude_error_deg: {max: 0.2, marginal: 0.1, rule: guarded, guard_band: 1,
                             inconclusive: retest}

teardown:
  - name: lights-off
    leds: off
