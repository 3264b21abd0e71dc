# The calibration of fixtures/rigs/sim.yaml's sensor as built, as the calibration
# station writes it: `ypsrig run procedures/calibration.yaml --rig fixtures/rigs/sim.yaml
# --serial YPS-000001` (OUT/calibration.yaml). The crash trials measure with it
# (--calibration), as the acceptance station does.
format: ypsrig-calibration-1
sensor: "yps-paper"
model: physical
created: "2026-12-12T10:23:46Z"
source:
  file: "journal.db step calibration"
  sha256: ""
  points: 252
sigma_px: 0.05
design:
  verdict: ok
  message: ""
  worst_ratio: 0.6824921449928311
  height_span_mm: 190.68554824488479
  probes:
    - {height_mm: 1547.6289176261391, calibration_std_mm: 0.17713053591135783, noise_std_mm: 0.25953490778010113, points: 237}
    - {height_mm: 1741.0825323294066, calibration_std_mm: 0.1119644807861559, noise_std_mm: 0.3304817905764663, points: 245}
    - {height_mm: 1934.5361470326739, calibration_std_mm: 0.06838184982985317, noise_std_mm: 0.4093253808813613, points: 243}
    - {height_mm: 2127.9897617359416, calibration_std_mm: 0.1462042308705749, noise_std_mm: 0.49690685221268915, points: 243}
    - {height_mm: 2321.4433764392084, calibration_std_mm: 0.2797086226127079, noise_std_mm: 0.59301071942475, points: 243}
ccd: {type: tcd1304, pixels: 3648, pitch_mm: 0.008, raw_elements: 3694, leading_elements: 32, shielded: [16, 27]}
margin_px: 16
units:
  - model: physical
    rms_px: 0.05533041721277819
    points_used: 251
    parameters: {theta_deg: 270.4947313090716, c_mm: 56.12118693529047, f_mm: 38.071612473069145, h_mm: 38.89253456984959, y0_mm: 0.02133670607815031, alpha_deg: 0.11443048642072506, beta_deg: -0.06957684119819824, k3_per_mm2: 9.892121399117713e-07}
    sigma: {theta_deg: 0.0002302102928116491, c_mm: 0.037869231262280624, f_mm: 0.0038256001349025446, h_mm: 0.18970093399569238, y0_mm: 0.0010347805664254397, alpha_deg: 0.0010590606383920306, beta_deg: 0.0012984786640899584, k3_per_mm2: 6.335313629083137e-08}
    not_identifiable: []
  - model: physical
    rms_px: 0.04948729360715844
    points_used: 250
    parameters: {theta_deg: 30.374931647290694, c_mm: 54.97761137538803, f_mm: 37.94892612984159, h_mm: 39.036577037985374, y0_mm: -0.03400553403605152, alpha_deg: -0.09634678281791259, beta_deg: 0.07191640370664439, k3_per_mm2: 4.551623239877084e-09}
    sigma: {theta_deg: 0.00020617020504584203, c_mm: 0.03413056620416548, f_mm: 0.0034846884514553806, h_mm: 0.17301376276689023, y0_mm: 0.0009460825247546948, alpha_deg: 0.0009626515347369896, beta_deg: 0.001165289242925593, k3_per_mm2: 5.850027787527521e-08}
    not_identifiable: []
  - model: physical
    rms_px: 0.0542802261756171
    points_used: 249
    parameters: {theta_deg: 150.5248363839836, c_mm: 55.164187377551706, f_mm: 38.11060354852776, h_mm: 39.01570948112454, y0_mm: 0.012314419412122694, alpha_deg: 0.11113321194874752, beta_deg: 0.08209470712502052, k3_per_mm2: -7.825724917899403e-07}
    sigma: {theta_deg: 0.00022539928836755657, c_mm: 0.03730572132386544, f_mm: 0.0038273331297241087, h_mm: 0.18918444557178937, y0_mm: 0.0010517211946829647, alpha_deg: 0.0010738192638704703, beta_deg: 0.001283126648996486, k3_per_mm2: 6.422239325615851e-08}
    not_identifiable: []
