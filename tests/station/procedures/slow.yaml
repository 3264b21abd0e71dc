# A long run for the station's browser tests that act while a run goes on
# (Stop mid-run, reload mid-run, two viewers, a second start refused,
# Abort): 200 poses, served with `--sim-speed 0.25` (about 0.15 s a pose,
# 30 s in all) so that the run is surely still measuring when the test acts
# and the CPU stays free for the browser. The tests stop it; nobody waits for
# its end. Not calibrated (no Ceres fit to wait for): measured with the
# nominal sensor model its errors are over the limit, which the running
# view's plot shows as such.
procedure: station-slow
version: 1
description: 200 poses (browser tests of the station stop it mid-run).
requires: {sensor: yps, min_leds: 3}

setup:
  - prompt: {text: "Scan the sensor's serial number", pattern: "^YPS-[0-9]{6}$", into: serial}
  - name: home
    home: all

main:
  - measure:
      name: sweep
      poses: {grid: {x: {from: -150, to: 150, count: 10}, y: {from: -150, to: 150, count: 10}, z: 60}}
      repeat: 2
      limits:
        position_error_mm: {max: 3.0}

teardown:
  - name: lights-off
    leds: off
  - name: park
    home: all
