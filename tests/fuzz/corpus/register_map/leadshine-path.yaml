# Leadshine EM2RS / DM-RS, path (PR) mode with path 0 (one drive per axis).
# 32-bit values high word first. Scales assume 10000 pulses/rev on a 5 mm
# lead (0.0005 mm/pulse, 1 rpm = 0.08333 mm/s). Accel/decel registers are in
# ms per 1000 rpm (an inverse unit), so the map writes constants. The
# position feedback address (0x602C) and the alarm reset (0x1801 <- 0x1111)
# are model-dependent: check your manual.
map: leadshine-path
description: Leadshine EM2RS/DM-RS path mode (PR0)
transport: {type: tcp, port: 502, unit: 1, response_timeout_ms: 500, byte_timeout_ms: 500,
            max_read_registers: 16, max_write_registers: 16, inter_frame_delay_ms: 2,
            reconnect: {attempts: 3, backoff_ms: 50, max_backoff_ms: 400}}
axes: {addressing: unit, max: 6}
fields:
  pr_mode:     {address: 0x6200, type: u16}            # 0x01 absolute, 0x41 relative
  pr_position: {address: 0x6201, type: i32, scale: 0.0005}
  pr_speed:    {address: 0x6203, type: u16, scale: 0.0833333}  # rpm -> mm/s
  pr_accel:    {address: 0x6204, type: u16}            # ms / 1000 rpm
  pr_decel:    {address: 0x6205, type: u16}
  trigger:     {address: 0x6002, type: u16}            # 0x10 + n path n, 0x20 home, 0x40 e-stop
  aux_command: {address: 0x1801, type: u16}            # 0x1111 reset the current alarm
  status:      {address: 0x1003, type: u16}
  alarm_code:  {address: 0x2203, type: u16}
  position:    {address: 0x602C, type: i32, scale: 0.0005}
bits:
  alarm:       {field: status, bit: 0}
  enabled:     {field: status, bit: 1}
  busy:        {field: status, bit: 2}                 # running
  cmd_done:    {field: status, bit: 4}
  in_position: {field: status, bit: 5}                 # path done
  homed:       {field: status, bit: 6}
roles: {position: position, alarm_code: alarm_code}
commands:
  move:
    - block_write:
        - {field: pr_mode, value: 0x01}
        - {field: pr_position, value: $target}
        - {field: pr_speed, value: $speed}
        - {field: pr_accel, value: 100}
        - {field: pr_decel, value: 100}
    - write: {field: trigger, value: 0x10}
  home:
    - write: {field: trigger, value: 0x20}
  stop:
    - write: {field: trigger, value: 0x40}
  reset_alarm:
    - write: {field: aux_command, value: 0x1111}
    - wait: {until: {alarm: false}, timeout_ms: 1000}
completion:
  started: {busy: true}
  done: {busy: false, in_position: true}
  fault: {alarm: true}
  start_timeout_ms: 500
  done_timeout_ms: 30000
motion: {speed: 100, accel: 1000, decel: 1000, poll_ms: 10}
