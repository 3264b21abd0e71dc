procedure: home-forms
version: 1
setup:
  - {name: home, home: {axes: all, reference: always}}
main:
  - {name: home-xy, home: [x, y]}
  - {name: home-if-needed, home: {axes: [x, yaw], reference: if-needed}}
teardown:
  - {name: park, home: all}
