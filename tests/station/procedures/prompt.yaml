# A run with an operator prompt in the middle (tests/station: a prompt
# answered in the page): calibrated in setup like quick.yaml, one pose, then
# the operator confirms, then another.
procedure: station-prompt
version: 1
description: One pose, an operator prompt, one more pose (browser tests of the station).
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
      name: before
      poses: {list: [[0, 0, 40, 0]]}
      limits:
        position_error_mm: {max: 3.0}
  - name: door
    prompt: {text: "Close the enclosure door, then confirm", into: door}
  - measure:
      name: after
      poses: {list: [[50, 50, 60, 20]]}
      limits:
        position_error_mm: {max: 3.0}

teardown:
  - name: lights-off
    leds: off
