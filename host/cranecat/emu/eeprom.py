"""ESC side of the SII EEPROM interface (registers 0x0500-0x050F).

0x0502 control/status (16 bit):
  bit 0  ECAT write enable (only valid together with a write command, self-clearing)
  bit 6  1 = 8-byte reads       bit 7  1 = two address bytes (EEPROM > 16 kbit)
  bits 8-10 command: 0 idle/NOP, 1 read, 2 write, 4 reload
  bit 11 checksum error in the ESC configuration area
  bit 12 EEPROM not loaded      bit 13 error acknowledge/command (missing ACK, invalid command)
  bit 14 error write enable     bit 15 busy
0x0504 word address, 0x0508 data (read: 8 bytes; write: one word).
Commands take time (busy); commands written while busy are ignored; writing a new command
(NOP included) clears the error bits 13/14.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Callable

from . import registers as reg
from .sii import EepromImage

WRITE_ENABLE = 0x0001
READ_8_BYTES = 0x0040
TWO_ADDRESS_BYTES = 0x0080
COMMAND_MASK = 0x0700
CMD_NOP, CMD_READ, CMD_WRITE, CMD_RELOAD = 0x0000, 0x0100, 0x0200, 0x0400
CHECKSUM_ERROR = 0x0800
NOT_LOADED = 0x1000
ERROR_ACK_COMMAND = 0x2000
ERROR_WRITE_ENABLE = 0x4000
BUSY = 0x8000

_STATIC_BITS = READ_8_BYTES | TWO_ADDRESS_BYTES


@dataclass(frozen=True)
class EepromTiming:
    """How long commands keep the interface busy (I2C EEPROM at 400 kHz, 5 ms write cycle)."""
    read_s: float = 300e-6
    write_s: float = 3e-3
    reload_s: float = 1e-3


class SiiInterface:
    def __init__(self, memory: bytearray, image: EepromImage,
                 reload_config: Callable[[], bool], timing: EepromTiming = EepromTiming()):
        self.mem = memory
        self.image = image
        self.reload_config = reload_config      # copies the config area into registers; False = CRC error
        self.timing = timing
        self._pending: tuple[int, int, float] | None = None   # (command, word address, done at)
        self.status = _STATIC_BITS
        self.commands_executed = 0

    def _store_status(self, command_bits: int = 0) -> None:
        struct.pack_into("<H", self.mem, reg.EEPROM_CONTROL, self.status | command_bits)

    def power_on(self) -> None:
        self._pending = None
        ok = self.reload_config()
        self.status = _STATIC_BITS | (0 if ok else CHECKSUM_ERROR)
        self._store_status()

    def on_control_write(self, written: int, now_s: float) -> None:
        """Called after the master wrote 0x0502/0x0503 (address/data already stored)."""
        if self._pending is not None:
            self._store_status(self._pending[0])     # busy: the write is ignored
            return
        command = written & COMMAND_MASK
        self.status &= ~(ERROR_ACK_COMMAND | ERROR_WRITE_ENABLE)
        address = struct.unpack_from("<I", self.mem, reg.EEPROM_ADDRESS)[0]
        if command == CMD_NOP:
            self._store_status()
            return
        if command not in (CMD_READ, CMD_WRITE, CMD_RELOAD):
            self.status |= ERROR_ACK_COMMAND
            self._store_status()
            return
        if command == CMD_WRITE and not written & WRITE_ENABLE:
            self.status |= ERROR_WRITE_ENABLE
            self._store_status()
            return
        duration = {CMD_READ: self.timing.read_s, CMD_WRITE: self.timing.write_s,
                    CMD_RELOAD: self.timing.reload_s}[command]
        self._pending = (command, address, now_s + duration)
        self.status |= BUSY
        self._store_status(command)
        if duration <= 0:
            self.refresh(now_s)

    def refresh(self, now_s: float) -> None:
        """Finish a running command once its time is up."""
        if self._pending is None or now_s < self._pending[2]:
            return
        command, address, _ = self._pending
        self._pending = None
        self.status &= ~BUSY
        self.commands_executed += 1
        if command == CMD_READ:
            # two address bytes go out on I2C: the chip sees the low 16 bits of the byte address
            self.mem[reg.EEPROM_DATA:reg.EEPROM_DATA + 8] = self.image.read(address & 0x7FFF, 8)
        elif command == CMD_WRITE:
            word = bytes(self.mem[reg.EEPROM_DATA:reg.EEPROM_DATA + 2])
            self.image.write_word(address & 0x7FFF, word)
        elif command == CMD_RELOAD:
            if self.reload_config():
                self.status &= ~CHECKSUM_ERROR
            else:
                self.status |= CHECKSUM_ERROR
        self._store_status()

    @property
    def busy(self) -> bool:
        return self._pending is not None
