# The failing unit of the station's browser tests (tests/station): quick.yaml
# without its calibration step, so the unit is measured with the rig file's
# nominal sensor model while the simulated unit as built differs from it (as
# a unit shipped with another unit's calibration, or none): its position
# errors are several mm, over the 3 mm limit, and the run FAILs naming
# position_error_mm. (The sim rigs themselves measure well: calibrated,
# sim.yaml and sim-tilt.yaml both PASS.)
procedure: station-uncalibrated
version: 1
description: Three poses with the nominal sensor model against the acceptance limits (browser tests of the station).
requires: {sensor: yps, min_leds: 3}

setup:
  - prompt: {text: "Scan the sensor's serial number", pattern: "^YPS-[0-9]{6}$", into: serial}
  - name: home
    home: all

main:
  - measure:
      name: accuracy
      poses: {list: [[0, 0, 40, 0], [100, -50, 60, 30], [-80, 120, 80, -45]]}
      limits:
        position_error_mm: {max: 3.0}
        attitude_error_deg: {max: 0.2}
        leds_seen: {min: 3}

teardown:
  - name: lights-off
    leds: off
  - name: park
    home: all
