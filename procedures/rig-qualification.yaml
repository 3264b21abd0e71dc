# Rig qualification: the ceiling LEDs re-surveyed with a golden sensor (a
# calibrated YPS: give the rig its `calibration` or run with --calibration),
# jointly with the base Y and the mount X, then a short measurement with the
# re-surveyed LEDs on poses of its own. The re-survey is written into the
# run's output directory as leds-resurveyed.csv, a rig file's LED CSV
# (led,X,Y,Z,u_mm): review it, then make it the rig file's `positions`.
# The soft-limit corners at two heights and six yaws, so that every LED in
# reach is seen from several poses and the stage's motion triangulates them;
# on the paper's rig the four corner LEDs are out of view from everywhere in
# the volume and keep their survey (a WARNING names them; leds_resurveyed
# counts the others).
procedure: rig-qualification
version: 2
description: Re-survey of the ceiling LEDs and the stage's repeatability with the golden sensor, then a check measurement; writes the rig's qualification.
requires: {sensor: yps, min_leds: 3}
# A passed run writes OUT/qualification.yaml: the re-surveyed LEDs, the stage
# repeatability, the evidence, valid for 90 days. Give it to later runs with
# the rig file's `qualification:` or `ypsrig run --qualification`.
qualification: {writes: qualification.yaml, valid_days: 90}

setup:
  # The stage's repeatability is qualified from a fresh reference: the homing
  # routine runs even when the drives report one kept from earlier runs.
  - name: home
    home: {axes: all, reference: always}
    timeout_s: 300

main:
  - survey:
      name: survey
      poses: {grid: {x: [-300, 0, 300], y: [-300, 0, 300], z: [0, 150],
                      yaw_deg: [-180, -120, -60, 0, 60, 120]}}
      output: leds-resurveyed.csv
      limits:
        survey_rms_px: {max: 0.15}
        led_shift_mm: {max: 5}
        leds_resurveyed: {min: 21}
  # Four poses, each reached five times: the errors' scatter beyond the image
  # noise is the stage's repeatability (the upper 95 % bound of what the
  # golden sensor resolves goes into every later budget).
  - measure:
      name: stage-repeatability
      poses: {list: [[-150, -150, 30, -90], [150, -150, 120, 0], [150, 150, 30, 90],
                     [-150, 150, 120, 180]]}
      repeat: 5
      limits:
        stage_repeatability_mm: {max: 0.1}
        stage_repeatability_deg: {max: 0.01}
  - measure:
      name: check-measure
      poses: {grid: {x: [-100, 100], y: [-100, 100], z: [75], yaw_deg: [-60, 60]}}
      limits:
        position_error_mm: {max: 1.0}
        attitude_error_deg: {max: 0.1}

teardown:
  - name: lights-off
    leds: off
  - name: park
    home: all
