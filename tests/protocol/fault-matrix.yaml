# The short run every fault-matrix row injects its fault into (after pose 2
# of `accuracy`; tests/protocol/test_fault_matrix.cpp). Four small poses under
# the 3 x 3 centre of fixtures/rigs/sim.yaml's LED ceiling, all nine LEDs in
# view of every unit, so a lost LED reading shows in leds_seen. The limits
# are those of a sensor measured with its true model (the matrix's rig model
# is the simulated truth), about 2.5 and 5 times the largest errors of the
# fault-free run (0.60 mm point, 0.10 mm position): a reading taken from the
# wrong peak or a defective line is off by far more and shows.
procedure: protocol-fault-matrix
version: 1
description: Home, then point and pose accuracy at four poses; a fault is injected mid-run.
requires: {sensor: yps, min_leds: 3}

setup:
  - name: home
    home: all

main:
  - measure:
      name: accuracy
      poses: {list: [[0, 0, 0, 0], [10, -10, 0, 0], [-10, 10, 0, 0], [5, 5, 0, 0]],
              axes: [x, y, z, yaw_deg]}
      limits:
        point_error_mm: {max: 1.5}
        position_error_mm: {max: 0.5}
        leds_seen: {min: 9}
        valid_poses: {equals: 4}

teardown:
  - name: lights-off
    leds: off
