# An as-built description of a YPS: every physical parameter per unit
# (SENSOR_MODEL.md). Values are a plausible assembly, not a measured part.
sensor: yps-as-built-example
type: yps
ccd: {type: tcd1304, pixels: 3648, pitch_mm: 0.008, raw_elements: 3694, leading_elements: 32, shielded: [16, 27]}
margin_px: 16
units:
  - {theta_deg: 270, c_mm: 55.40, f_mm: 38.00, h_mm: 38.00, y0_mm: 0.00, alpha_deg: 0.3, beta_deg: 0.0, k3_per_mm2: 0}
  - {theta_deg: 30,  c_mm: 55.55, f_mm: 38.38, h_mm: 38.10, y0_mm: 0.20, alpha_deg: 0.0, beta_deg: -0.3, k3_per_mm2: 3.2e-6}
  - {theta_deg: 150, c_mm: 55.25, f_mm: 37.62, h_mm: 37.95, y0_mm: -0.1, alpha_deg: -0.2, beta_deg: 0.2, k3_per_mm2: 0}
