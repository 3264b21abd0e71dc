# The paper's prototype (Zheng Xue et al. 2020, Table 1): f 38 mm, l1 29.1 mm,
# l2 40.85 mm (so c = 55.4 mm), three TCD1304 in the nominal "y" layout.
sensor: yps-paper
type: yps
ccd: {type: tcd1304}
margin_px: 16          # the outermost 16 pixels sit under the lens's worst region
layout: {type: y, f_mm: 38, l1_mm: 29.1, l2_mm: 40.85, yaw0_deg: 0}
