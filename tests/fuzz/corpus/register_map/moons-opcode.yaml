# Moons' / Applied Motion (SCL opcodes over Modbus; one drive per axis).
# 40001-style register numbers are 1-based: 40031 is address 30. 32-bit values
# high word first. Scales assume 20000 counts/rev on a 10 mm lead. The speed
# register (40030, 1/240 rps) and the stop opcode (0xE1) are from the vendor's
# Modbus manual; check them for your model.
map: moons-opcode
description: Moons' / Applied Motion, opcode register style
transport: {type: tcp, port: 502, unit: 1, response_timeout_ms: 500, byte_timeout_ms: 500,
            max_read_registers: 40, max_write_registers: 40,
            reconnect: {attempts: 3, backoff_ms: 50, max_backoff_ms: 400}}
axes: {addressing: unit, max: 6}
fields:
  alarm_bits:  {address: 0, type: u16}                 # 40001
  status:      {address: 1, type: u16}                 # 40002
  encoder_pos: {address: 4, type: i32, scale: 0.0005}  # 40005-06
  velocity:    {address: 29, type: u16, scale: 0.0020833}  # 40030, 1/240 rps -> mm/s
  target:      {address: 30, type: i32, scale: 0.0005} # 40031-32
  opcode:      {address: 124, type: u16}               # 40125
bits:
  enabled:     {field: status, bit: 0}
  alarm:       {field: status, bit: 2}                 # fault
  in_position: {field: status, bit: 3}
  busy:        {field: status, bit: 4}                 # moving
  homing:      {field: status, bit: 10}
roles: {position: encoder_pos, alarm_code: alarm_bits}
commands:
  enable:
    - write: {field: opcode, value: 0x9F}
  move:
    - write: {field: velocity, value: $speed}
    - block_write:
        - {field: target, value: $target}
    - write: {field: opcode, value: 0x66}
  home:
    - write: {field: opcode, value: 0x6E}
  stop:
    - write: {field: opcode, value: 0xE1}
  reset_alarm:
    - write: {field: opcode, value: 0xBA}
    - wait: {until: {alarm: false}, timeout_ms: 1000}
completion:
  started: {busy: true}
  done: {busy: false, in_position: true}
  fault: {alarm: true}
  start_timeout_ms: 500
  done_timeout_ms: 30000
motion: {speed: 50, accel: 500, decel: 500, poll_ms: 10}
