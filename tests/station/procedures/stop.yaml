# The Stop-at-the-hardware-side flow of the station's browser tests
# (tests/station): the stage and LEDs are Modbus devices served by `ypsrig sim
# serve` (real libmodbus on both sides of loopback), the CCD the in-process
# sim, which does not see the served world's LEDs: the limit only counts.
# Home, a near pose, then one at the end of a 280 mm travel (2.8 s at the
# simulated drive's speed): the test presses Stop during that move. Same
# recipe as tests/station_server/test_station_hardware.cpp.
procedure: station-stop
version: 1
description: A long move to be stopped (browser tests of the station, Modbus rig).
setup:
  - {name: home, home: all}
main:
  - measure:
      name: sweep
      poses: {list: [[10, 0, 0, 0], [290, 0, 0, 5], [290, 10, 0, 5]]}
      limits:
        leds_seen: {min: 0}
teardown:
  - {name: lights-out, leds: off}
