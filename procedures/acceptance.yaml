# Acceptance of one YPS on a rig (the factory run). The stage's ground truth
# is Y · K(q) · X; X (mount) and Y (base) are first registered on poses with
# yaw diversity, then accuracy is measured on DIFFERENT poses (the engine
# refuses to evaluate on the registration set). Limits follow the paper's
# claims: point error <= 3 mm at about 2 m. Accuracy limits use the guarded
# decision rule (ISO 14253-1): a value passes only when it is inside its
# limit by the guard band w = 1 x U (its expanded uncertainty, k = 2); within
# w of the limit it is inconclusive and the step is measured once more, then
# FAILs (procedures/README.md, "Decision rules").
procedure: yps-acceptance
version: 1
description: Registration, point and pose accuracy by depth band, repeatability.
requires: {sensor: yps, min_leds: 3}
# The rig's qualification (procedures/rig-qualification.yaml) gives the LED
# positions and the stage term of the budget: a rig without one is measured
# with a WARNING in the record; an expired one is refused.
qualification: {missing: warn, expired: refuse}

setup:
  - prompt: {text: "Scan the sensor's serial number", pattern: "^YPS-[0-9]{6}$", into: serial}
  - name: home
    home: all
    timeout_s: 300
  - check:
      name: lights-and-dark
      limits:
        dark_level_counts: {max: 2000}
        leds_seen: {min: 3}

main:
  # Every LED the model predicts visible from home must light: a dead or weak
  # ceiling LED is a rig fault (min SNR ~60 on a healthy rig, ~3 with a dead
  # LED). In main, so that the sensor's accuracy is still measured.
  - check:
      name: led-bank
      limits:
        peak_snr: {min: 20, marginal: 10}

  - register:
      name: registration
      poses: {grid: {x: [-150, 150], y: [-150, 150], z: [40], yaw_deg: [-120, 0, 120]}}
      min_rotation_deg: 90
      limits:
        registration_rms_mm: {max: 1.0, marginal: 0.5}

  - measure:
      name: accuracy-low
      poses: {random: {count: 10, seed: 7, inside: field_of_view,
                       x: [-200, 200], y: [-200, 200], z: [0, 60], yaw_deg: [-170, 170]}}
      limits:
        point_error_mm: {max: 3.0, marginal: 1.0, rule: guarded, guard_band: 1, inconclusive: retest}
        point_error_mm_rms: {metric: point_error_mm, stat: rms, max: 1.5, rule: guarded}
        position_error_mm: {max: 3.0, marginal: 1.0, rule: guarded, guard_band: 1, inconclusive: retest}
        attitude_error_deg: {max: 0.2, marginal: 0.1, rule: guarded, guard_band: 1,
                             inconclusive: retest}
        leds_seen: {min: 3}

  - measure:
      name: accuracy-high
      poses: {random: {count: 10, seed: 8, inside: field_of_view,
                       x: [-200, 200], y: [-200, 200], z: [100, 180], yaw_deg: [-170, 170]}}
      limits:
        point_error_mm: {max: 3.0, marginal: 1.0, rule: guarded, guard_band: 1, inconclusive: retest}
        position_error_mm: {max: 3.0, marginal: 1.0, rule: guarded, guard_band: 1, inconclusive: retest}
        attitude_error_deg: {max: 0.2, marginal: 0.1, rule: guarded, guard_band: 1,
                             inconclusive: retest}
        leds_seen: {min: 3}

  - name: repeatability-group
    retry: {limit: 1, delay_s: 1, on_exhausted: fail}
    steps:
      - measure:
          name: repeatability
          poses: {list: [[10, -10, 80, 30]]}
          repeat: 5
          limits:
            point_repeatability_mm: {max: 1.0, marginal: 0.5}
            position_repeatability_mm: {max: 0.5, marginal: 0.25}

teardown:
  - name: lights-off
    leds: off
  - name: park
    home: all
