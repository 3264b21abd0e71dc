# The simulator's own register map: one controller, up to six axes, axis i's
# registers at address + 32 i. Served by `ypsrig sim serve --map sim`.
map: sim
description: ypsrig simulated multi-axis controller (one unit, stride addressing)
transport: {type: tcp, port: 1502, unit: 1, response_timeout_ms: 500, byte_timeout_ms: 500,
            max_read_registers: 125, max_write_registers: 123,
            reconnect: {attempts: 3, backoff_ms: 50, max_backoff_ms: 400}}
axes: {addressing: stride, stride: 32, max: 6}
fields:
  target:      {table: holding, address: 0, type: i32, scale: 0.001}   # mm or deg
  speed:       {table: holding, address: 2, type: u32, scale: 0.001}   # per s
  accel:       {table: holding, address: 4, type: u32, scale: 0.001}   # per s^2
  decel:       {table: holding, address: 6, type: u32, scale: 0.001}
  command:     {table: holding, address: 8, type: u16}  # 1 move, 2 home, 3 stop, 4 reset, 5 enable
  position:    {table: input, address: 0, type: i32, scale: 0.001}
  status:      {table: input, address: 2, type: u16}
  alarm_code:  {table: input, address: 3, type: u16}
bits:
  busy:        {field: status, bit: 0}
  in_position: {field: status, bit: 1}
  alarm:       {field: status, bit: 2}
  ready:       {field: status, bit: 3}
  homed:       {field: status, bit: 4}
  enabled:     {field: status, bit: 5}
roles: {position: position, alarm_code: alarm_code}
commands:
  enable:
    - write: {field: command, value: 5}
  move:
    - block_write:
        - {field: target, value: $target}
        - {field: speed, value: $speed}
        - {field: accel, value: $accel}
        - {field: decel, value: $decel}
        - {field: command, value: 1}
  home:
    - write: {field: command, value: 2}
  stop:
    - write: {field: command, value: 3}
  reset_alarm:
    - write: {field: command, value: 4}
    - wait: {until: {alarm: false}, timeout_ms: 1000}
completion:
  started: {busy: true}
  done: {busy: false, in_position: true}
  fault: {alarm: true}
  start_timeout_ms: 500
  done_timeout_ms: 20000
motion: {speed: 200, accel: 2000, decel: 2000, poll_ms: 5, settle_ms: 0}
