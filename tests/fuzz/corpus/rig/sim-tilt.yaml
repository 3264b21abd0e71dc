# sim.yaml with a tilt (pitch) axis on the yaw table: an X-Y-Z-yaw-pitch stage
# YPS on a mount, a 5 x 5 ceiling grid of LEDs 500 mm apart about 2 m above
# the sensor (so that at least three are seen from everywhere in the test
# volume; tests/unit/rig checks it), and the simulated world's truth: the
# sensor as built, the true mount X and base Y, stage dynamics and geometry
# errors. `ypsrig run --rig fixtures/rigs/sim.yaml` needs no hardware.
# Schema: fixtures/README.md, "Rig files".
rig: sim-paper-prototype-tilt

stage:
  driver: sim
  axes: [x, y, z, yaw, pitch]
  soft_limits: {x: [-300, 300], y: [-300, 300], z: [0, 200], yaw_deg: [-180, 180], pitch_deg: [-15, 15]}
  travel: {x: [-320, 320], y: [-320, 320], z: [-5, 210], yaw_deg: [-185, 185], pitch_deg: [-20, 20]}
  dynamics:   # values in the axis' unit (mm or degrees), per s / per s^2
    x: {max_velocity: 100, max_acceleration: 500, encoder_resolution: 0.0005,
        in_position_window: 0.002, settle_ms: 20, ringing_amplitude: 0.02,
        ringing_frequency_hz: 12, ringing_decay_ms: 40, repeatability_sigma: 0.002}
    y: {max_velocity: 100, max_acceleration: 500, encoder_resolution: 0.0005,
        in_position_window: 0.002, settle_ms: 20, ringing_amplitude: 0.025,
        ringing_frequency_hz: 9, ringing_decay_ms: 50, repeatability_sigma: 0.002}
    z: {max_velocity: 30, max_acceleration: 200, encoder_resolution: 0.0002,
        in_position_window: 0.002, settle_ms: 30, ringing_amplitude: 0.01,
        ringing_frequency_hz: 20, ringing_decay_ms: 30, repeatability_sigma: 0.0015}
    yaw_deg: {max_velocity: 60, max_acceleration: 300, encoder_resolution: 0.0005,
              in_position_window: 0.003, settle_ms: 30, ringing_amplitude: 0.01,
              ringing_reference: 45, repeatability_sigma: 0.001}
    pitch_deg: {max_velocity: 20, max_acceleration: 100, encoder_resolution: 0.0005,
                in_position_window: 0.003, settle_ms: 40, ringing_amplitude: 0.008,
                ringing_reference: 10, repeatability_sigma: 0.0015}
  kinematic_errors:   # the stage as built (truth); the sequencer assumes an ideal one
    x: {scale_error: 5.0e-5, tilt_deg: [0.002, -0.001]}
    y: {scale_error: -3.0e-5, tilt_deg: [0.003, 0.001]}
    z: {scale_error: 2.0e-5, tilt_deg: [0.005, -0.004]}
    yaw_deg: {scale_error: 1.0e-5, tilt_deg: [0.003, 0.002], pivot_offset_mm: [0.03, -0.02, 0]}
    pitch_deg: {tilt_deg: [0.004, -0.002], pivot_offset_mm: [0, 0.05, -0.04]}
  power_on: {x: 17.5, y: -8.2, z: 40, yaw_deg: 3}
  home: {x: 0, y: 0, z: 0, yaw_deg: 0, pitch_deg: 0}

leds:
  driver: sim
  positions: sim-ceiling-leds.csv   # led,X,Y,Z in the world frame (mm), as surveyed

ccd:
  driver: sim
  optics: {led_intensity_e_per_s: 5.0e7, led_diameter_mm: 5, ambient_e_per_px_per_s: 2000,
           master_clock_hz: 2.0e6}
  lens: {focus_distance_mm: 2000, aperture_mm: 4, psf_sigma_px: 1.0}
  electronics: {adc_bits: 16, dark_level_adu: 60000, gain_e_per_adu: 0.6, full_well_e: 24000,
                read_noise_e: 60, dark_current_e_per_s: 8000, prnu_rms: 0.005, dsnu_rms: 0.02,
                fixed_pattern_seed: 1304}

sensor: ../sensors/yps-paper.yaml          # nominal: what the procedure starts from
mount: {xyz: [0, 0, 85], rpy_deg: [0, 0, 0]}   # flange -> body, as drawn
base: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}     # world -> stage base, as drawn

world:   # the simulated truth (sim only)
  seed: 20200401
  mount: {xyz: [0.35, -0.22, 85.40], rpy_deg: [0.05, -0.03, 0.40]}
  base: {xyz: [2.50, -1.80, 0.60], rpy_deg: [0.01, -0.02, 0.05]}
  sensor_as_built:   # assembly errors of a plausible unit: f, c, h ~0.1 mm, y0 ~30 um, tilts ~0.1 deg
    sensor: yps-sim-as-built
    type: yps
    ccd: {type: tcd1304}
    margin_px: 16
    units:
      - {theta_deg: 270.05, c_mm: 55.46, f_mm: 38.07, h_mm: 38.04, y0_mm: 0.021, alpha_deg: 0.08, beta_deg: -0.05, k3_per_mm2: 1.0e-6}
      - {theta_deg: 29.93, c_mm: 55.33, f_mm: 37.95, h_mm: 37.98, y0_mm: -0.034, alpha_deg: -0.06, beta_deg: 0.09, k3_per_mm2: 0}
      - {theta_deg: 150.08, c_mm: 55.41, f_mm: 38.11, h_mm: 38.09, y0_mm: 0.012, alpha_deg: 0.11, beta_deg: 0.04, k3_per_mm2: -0.8e-6}
