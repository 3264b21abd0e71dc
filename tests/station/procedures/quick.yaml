# A short acceptance for the station's browser tests (tests/station): the
# serial asked before the run, homing, the unit calibrated in setup (as
# procedures/nightly-regression.yaml does: the sim's sensor as built is not
# the nominal one), three poses measured against the acceptance limits,
# teardown. Under a second on the sim rig, so the suite stays short under ASan.
procedure: station-quick
version: 1
description: Calibrate, then three poses against the acceptance limits (browser tests of the station).
requires: {sensor: yps, min_leds: 3}

setup:
  - prompt: {text: "Scan the sensor's serial number", pattern: "^YPS-[0-9]{6}$", into: serial}
  - name: home
    home: all
  - calibrate:
      name: calibration
      poses: {grid: {x: [-150, 150], y: [0], z: [0, 90, 180], yaw_deg: [-120, 0, 120]}}
      model: physical
      limits:
        calibration_rms_px: {max: 0.5}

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
