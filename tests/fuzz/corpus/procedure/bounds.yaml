procedure: b
version: 1
max_poses: 50
main:
  - measure:
      poses: {grid: {x: {from: 1e17, to: 1.0000000000001e17, step: 1}}}
  - measure:
      poses: {random: {count: 40, seed: 1, inside: field_of_view, x: [-1, 1]}}
  - calibrate: {poses: {list: [[0, 0, 60, 0]]}, output: ../x.yaml}
  - mesure: {a: &a [1, 1, 1], b: [*a, *a, *a]}
  - wait: 1
    wait: 2
