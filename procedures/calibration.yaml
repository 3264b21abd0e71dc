# Calibration of one YPS on a rig (its own station, before acceptance). At
# every pose the body-frame LED coordinates come from the stage
# (p_body = (Y · K(q) · X)^-1 · A_world); the units' parameters are fitted
# jointly with the mount X and base Y (the plan has yaw diversity) and the
# calibration file is written into the run's output directory, where
# `ypsrig run acceptance.yaml --calibration FILE` reads it. Three heights so
# that f and h are determined (the design check warns otherwise).
procedure: yps-calibration
version: 1
description: Physical-model calibration of the three units, jointly with X and Y.
requires: {sensor: yps, min_leds: 3}

setup:
  - prompt: {text: "Scan the sensor's serial number", pattern: "^YPS-[0-9]{6}$", into: serial}
  - name: home
    home: all
    timeout_s: 300

main:
  - calibrate:
      name: calibration
      poses: {grid: {x: [-150, 150], y: [-150, 150], z: [0, 90, 180], yaw_deg: [-120, 0, 120]}}
      model: physical
      output: calibration.yaml
      limits:
        calibration_rms_px: {max: 0.5, marginal: 0.2}
        valid_poses: {min: 30}

teardown:
  - name: lights-off
    leds: off
  - name: park
    home: all
