format: ypsrig-qualification-1
qualified_utc: "2026-12-17T22:06:56.267Z"
valid_until_utc: "2027-03-17T22:06:56.267Z"
rig:
  name: "sim-paper-prototype"
  file: "fixtures/rigs/sim.yaml"
  sha256: "47653bb76253066c42b021923392c325076cbf80916a366add06d1157a1d60b3"
procedure: {name: "rig-qualification", version: "2", file: "procedures/rig-qualification.yaml", sha256: "c2"}
calibration: {file: "calibration.yaml", sha256: "c0"}
run: {uuid: "3d187ae7-bf18-44f2-8255-22637b607eca", id: 2, journal: "journal.db"}
software_version: "0.1.0"
stage_repeatability:
  position_mm: 0.05
  attitude_deg: 0.0014
leds:
  - {name: "L01", xyz: [-999.28, -1001.95, 2103.22], u_mm: 1}
  - {name: "L02", xyz: [-497.35, -1000.22, 2105.28], u_mm: 0.0448}
  - {name: "L03", xyz: [0.25, -999.26, 2099.35], u_mm: 0.0408}
results:
  - {step: "survey", name: "survey_rms_px", value: 0.049, unit: "px"}
