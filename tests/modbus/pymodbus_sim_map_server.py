#!/usr/bin/python3
"""A Modbus TCP server written with pymodbus 3.0 (not by ypsrig's libmodbus
code) that implements the `sim` register map (fixtures/stages/sim.yaml) for
one axis: a peer we did not write, for ModbusStage to drive.

usage: pymodbus_sim_map_server.py PORT   (binds 127.0.0.1 only)

Registers (0-based, zero_mode=True; 32-bit values high word first):
  holding 0-1 target (i32, 0.001 mm), 2-3 speed (u32, 0.001 mm/s), 8 command
          (1 move, 2 home, 3 stop, 4 reset alarm, 5 enable)
  input   0-1 position (i32, 0.001 mm), 2 status (b0 busy, b1 in position,
          b2 alarm, b3 ready, b4 homed, b5 enabled), 3 alarm code
"""
import struct
import sys
import time

from pymodbus.datastore import (ModbusSequentialDataBlock, ModbusServerContext,
                                ModbusSlaveContext)
from pymodbus.server import StartTcpServer

MIN_BUSY_S = 0.05  # the busy edge stays visible to a poller


class Axis:
    def __init__(self):
        self.start = self.target = self.pos = 0.0
        self.speed = 100.0
        self.t0 = 0.0
        self.moving = False
        self.homed = False

    def update(self):
        if not self.moving:
            return
        dt = time.monotonic() - self.t0
        dist = self.target - self.start
        travelled = min(abs(dist), self.speed * dt)
        self.pos = self.start + (travelled if dist >= 0 else -travelled)
        if travelled >= abs(dist) and dt >= MIN_BUSY_S:
            self.pos = self.target
            self.moving = False

    def move(self, target, speed):
        self.update()
        self.start, self.target = self.pos, target
        self.speed = speed if speed > 0 else 100.0
        self.t0 = time.monotonic()
        self.moving = True

    def stop(self):
        self.update()
        self.moving = False
        self.target = self.pos


AXIS = Axis()


def words_to_i32(hi, lo):
    return struct.unpack(">i", struct.pack(">HH", hi, lo))[0]


def i32_to_words(v):
    return list(struct.unpack(">HH", struct.pack(">i", v)))


class Holding(ModbusSequentialDataBlock):
    def setValues(self, address, values):
        super().setValues(address, values)
        if address <= 8 < address + len(values):
            regs = super().getValues(0, 9)
            cmd = regs[8]
            if cmd == 1:
                AXIS.move(words_to_i32(regs[0], regs[1]) * 0.001,
                          ((regs[2] << 16) | regs[3]) * 0.001)
            elif cmd == 2:
                AXIS.homed = True
                AXIS.move(0.0, 100.0)
            elif cmd == 3:
                AXIS.stop()


class Inputs(ModbusSequentialDataBlock):
    def getValues(self, address, count=1):
        AXIS.update()
        in_pos = not AXIS.moving and abs(AXIS.pos - AXIS.target) < 1e-9
        status = ((1 if AXIS.moving else 0) | (2 if in_pos else 0) |
                  (0 if AXIS.moving else 8) | (16 if AXIS.homed else 0) | 32)
        image = i32_to_words(round(AXIS.pos * 1000)) + [status, 0]
        super().setValues(0, image)
        return super().getValues(address, count)


def main():
    port = int(sys.argv[1])
    slave = ModbusSlaveContext(hr=Holding(0, [0] * 64), ir=Inputs(0, [0] * 64),
                               co=ModbusSequentialDataBlock(0, [0] * 64),
                               di=ModbusSequentialDataBlock(0, [0] * 64), zero_mode=True)
    context = ModbusServerContext(slaves=slave, single=True)
    print(f"pymodbus sim-map server on 127.0.0.1:{port}", flush=True)
    StartTcpServer(context=context, address=("127.0.0.1", port))


if __name__ == "__main__":
    main()
