# Tracking in motion (issue 18): the sensor on a continuous path while the
# LEDs flash one per exposure; the SCAAT filter's pose after every flash is
# compared with the stage's truth at that flash's mid-exposure time
# (procedures/README.md, "track"). A calibration first (with X and Y
# estimated jointly, as in nightly-regression.yaml; nothing is written), so
# that the sensor model and the truth Y · K(q) · X are the rig's, not the
# drawing's. OUT/lissajous-1.track.csv holds every flash; its first columns
# replay offline: ypsrig track --calibration OUT/calibration.yaml
#   --leds fixtures/rigs/sim-ceiling-leds.csv --observations OUT/lissajous-1.track.csv
procedure: yps-dynamic
version: 1
description: Calibration, then dynamic position and attitude errors and latency on a Lissajous path.
requires: {sensor: yps, min_leds: 3}

setup:
  - name: home
    home: all
    timeout_s: 300
  - calibrate:
      name: calibration
      poses: {grid: {x: [-150, 150], y: [0], z: [0, 90, 180], yaw_deg: [-120, 0, 120]}}
      model: physical
      output: calibration.yaml   # OUT/calibration.yaml: `ypsrig track` can replay the flashes
      limits:
        calibration_rms_px: {max: 0.5}

main:
  - track:
      name: lissajous
      path:
        lissajous: {center: {x: 0, y: 0, z: 60, yaw_deg: 0},
                    amplitude: {x: 120, y: 90, yaw_deg: 30},
                    frequency_hz: {x: 0.1, y: 0.15, yaw_deg: 0.12},
                    duration_s: 10}
        ramp_s: 0.5
      flash_rate_hz: 50
      settle_s: 1.0
      limits:
        dynamic_position_error_mm: {max: 1.5}
        dynamic_position_p95_mm: {metric: dynamic_position_error_mm, stat: p95, max: 2.5}
        dynamic_position_max_mm: {metric: dynamic_position_error_mm, stat: max, max: 4.0}
        dynamic_attitude_error_deg: {max: 0.1}
        dynamic_attitude_max_deg: {metric: dynamic_attitude_error_deg, stat: max, max: 0.3}
        latency_ms: {max: 20}
        track_rejected_flashes: {max: 50}
        timestamp_offset_ms: {range: [-0.5, 0.5]}

teardown:
  - name: lights-off
    leds: off
