# Oriental Motor AZ series, direct data operation (one drive per axis; unit id
# of axis i = unit + i unless the rig file lists them). 32-bit values high word
# first. Scales assume 0.01 mm per step (e.g. a 10 mm lead, 1000 steps/rev);
# change them for your mechanics. Addresses from HARDWARE.md.
map: oriental-az
description: Oriental Motor AZ, direct data operation
transport: {type: tcp, port: 502, unit: 1, response_timeout_ms: 500, byte_timeout_ms: 500,
            max_read_registers: 32, max_write_registers: 32, inter_frame_delay_ms: 0,
            reconnect: {attempts: 3, backoff_ms: 50, max_backoff_ms: 400}}
axes: {addressing: unit, max: 6}
fields:
  dd_data_no:    {address: 0x0058, type: i32}
  dd_op_type:    {address: 0x005A, type: i32}          # 1 absolute, 2 incremental
  dd_position:   {address: 0x005C, type: i32, scale: 0.01}   # steps -> mm
  dd_speed:      {address: 0x005E, type: i32, scale: 0.01}   # Hz -> mm/s
  dd_accel:      {address: 0x0060, type: i32, scale: 0.01}   # Hz/s (0.001 kHz/s) -> mm/s^2
  dd_decel:      {address: 0x0062, type: i32, scale: 0.01}
  dd_current:    {address: 0x0064, type: i32, scale: 0.1}    # 1000 = 100.0 %
  dd_trigger:    {address: 0x0066, type: i32}          # 1 = start
  input_command: {address: 0x007D, type: u16}          # driver input command (lower)
  output_status: {address: 0x007F, type: u16}          # driver output status (lower)
  alarm_code:    {address: 0x0080, type: i32}          # present alarm
  feedback_pos:  {address: 0x00CC, type: i32, scale: 0.01}   # detection position
bits:
  start:         {field: input_command, bit: 3}
  zhome:         {field: input_command, bit: 4}
  stop_in:       {field: input_command, bit: 5}
  alm_rst:       {field: input_command, bit: 7}
  ready:         {field: output_status, bit: 5}
  alarm:         {field: output_status, bit: 7}
  sys_busy:      {field: output_status, bit: 8}
  busy:          {field: output_status, bit: 13}       # MOVE
  in_position:   {field: output_status, bit: 14}       # IN-POS
roles: {position: feedback_pos, alarm_code: alarm_code}
commands:
  move:
    - block_write:
        - {field: dd_data_no, value: 0}
        - {field: dd_op_type, value: 1}
        - {field: dd_position, value: $target}
        - {field: dd_speed, value: $speed}
        - {field: dd_accel, value: $accel}
        - {field: dd_decel, value: $decel}
        - {field: dd_current, value: 100}
        - {field: dd_trigger, value: 1}
  home:
    - pulse: {bit: zhome, width_ms: 20}
  stop:
    - pulse: {bit: stop_in, width_ms: 20}
  reset_alarm:
    - pulse: {bit: alm_rst, width_ms: 20}
    - wait: {until: {alarm: false}, timeout_ms: 1000}
completion:
  started: {busy: true}
  done: {busy: false, in_position: true}
  fault: {alarm: true}
  start_timeout_ms: 500
  done_timeout_ms: 30000
motion: {speed: 100, accel: 1000, decel: 1000, poll_ms: 10, settle_ms: 0}
