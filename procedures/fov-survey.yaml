# Field-of-view survey: how many LEDs every unit reads over the test volume
# (a rig-commissioning run, no accuracy limits). Poses outside the soft
# limits or where fewer than min_leds LEDs are predicted visible are refused
# before the stage moves, so the grid stays inside the predicted field of view.
procedure: yps-fov-survey
version: 1
description: LEDs seen and solvable poses over a grid of the test volume.
requires: {sensor: yps, min_leds: 3}

setup:
  - name: home
    home: all
    timeout_s: 300

main:
  - measure:
      name: survey
      poses: {grid: {x: [-200, 0, 200], y: [-200, 0, 200], z: [0, 180], yaw_deg: [0, 90]}}
      limits:
        leds_seen: {min: 3}
        leds_seen_mean: {metric: leds_seen, stat: mean, min: 3}
        valid_poses: {min: 36}

teardown:
  - name: lights-off
    leds: off
  - name: park
    home: all
