"""SyncManager buffer logic as the EtherCAT side sees it.

3-buffer mode: the writer always has a free buffer; a buffer becomes visible to the reader
only when its last byte has been written, so neither side ever sees a half-updated image.
1-buffer (mailbox) mode: a write fills the mailbox, which must be read before it can be
written again. The three physical buffers of 3-buffer mode are kept here, not in the
ESC's RAM (on the real chip buffers 2 and 3 are hidden behind start+length too).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

CONTROL_MODE_MASK = 0x03
MODE_BUFFERED = 0x00          # 3-buffer
MODE_MAILBOX = 0x02           # 1-buffer
CONTROL_DIRECTION_MASK = 0x0C
DIRECTION_ECAT_READS = 0x00   # "read": master reads, PDI writes (inputs)
DIRECTION_ECAT_WRITES = 0x04  # "write": master writes, PDI reads (outputs)
CONTROL_WATCHDOG_TRIGGER = 0x40

STATUS_WRITE_EVENT = 0x01     # buffer completely written
STATUS_READ_EVENT = 0x02      # buffer completely read
STATUS_MAILBOX_FULL = 0x08
STATUS_NO_BUFFER = 0x30       # 3-buffer: bits 4-5 = 11, no buffer written yet

ACTIVATE_ENABLE = 0x01


@dataclass
class SmConfig:
    start: int
    length: int
    control: int
    activate: int

    @classmethod
    def from_registers(cls, raw: bytes) -> "SmConfig":
        start, length, control, _status, activate, _pdi = struct.unpack("<HHBBBB", raw)
        return cls(start, length, control, activate)

    @property
    def enabled(self) -> bool:
        return bool(self.activate & ACTIVATE_ENABLE) and self.length > 0

    @property
    def ecat_writes(self) -> bool:
        return (self.control & CONTROL_DIRECTION_MASK) == DIRECTION_ECAT_WRITES

    @property
    def mailbox(self) -> bool:
        return (self.control & CONTROL_MODE_MASK) == MODE_MAILBOX

    @property
    def triggers_watchdog(self) -> bool:
        return bool(self.control & CONTROL_WATCHDOG_TRIGGER)


class SyncManager:
    def __init__(self, index: int, config: SmConfig):
        self.index = index
        self.config = config
        self.end = config.start + config.length
        self.pending = bytearray(config.length)     # buffer being filled by the writer side
        self.latest: bytes | None = None            # last complete buffer, what the reader gets
        self.status = 0 if config.mailbox else STATUS_NO_BUFFER
        self._buffer_no = 3
        self.writes_completed = 0

    # -- EtherCAT side -------------------------------------------------------------
    def overlaps(self, address: int, length: int) -> bool:
        return address < self.end and address + length > self.config.start

    def ecat_write(self, address: int, data: bytes | bytearray | memoryview) -> tuple[bool, bool]:
        """Write the overlapping part. Returns (accepted, completed_buffer)."""
        if not self.config.ecat_writes:
            return False, False
        if self.config.mailbox and self.status & STATUS_MAILBOX_FULL:
            return False, False                        # mailbox not yet read by the PDI
        lo = max(address, self.config.start)
        hi = min(address + len(data), self.end)
        self.pending[lo - self.config.start: hi - self.config.start] = data[lo - address: hi - address]
        if hi != self.end:
            return True, False
        self._commit(bytes(self.pending))
        return True, True

    def ecat_read(self, address: int, length: int) -> bytes | None:
        """Bytes of [address, address+length) inside this SM; None when the read is refused."""
        if self.config.ecat_writes:
            return None
        if self.config.mailbox and not self.status & STATUS_MAILBOX_FULL:
            return None
        lo = max(address, self.config.start)
        hi = min(address + length, self.end)
        source = self.latest if self.latest is not None else bytes(self.config.length)
        if hi == self.end:
            self.status |= STATUS_READ_EVENT
            if self.config.mailbox:
                self.status &= ~STATUS_MAILBOX_FULL
        return source[lo - self.config.start: hi - self.config.start]

    def ecat_peek(self, address: int, length: int) -> bytes:
        """Current content of the writer's buffer (for bit-wise read-modify-write)."""
        lo = max(address, self.config.start)
        hi = min(address + length, self.end)
        return bytes(self.pending[lo - self.config.start: hi - self.config.start])

    # -- PDI (application) side ----------------------------------------------------
    def pdi_read(self) -> bytes | None:
        """Latest complete buffer written by the master; None before the first one."""
        if self.config.mailbox:
            data = self.latest if self.status & STATUS_MAILBOX_FULL else None
            self.status &= ~STATUS_MAILBOX_FULL
            return data
        return self.latest

    def pdi_write(self, data: bytes) -> None:
        """Publish a complete input buffer for the master (3-buffer: atomic swap)."""
        buffer = bytes(data[:self.config.length]).ljust(self.config.length, b"\x00")
        self.pending[:] = buffer
        self._commit(buffer)

    def _commit(self, buffer: bytes) -> None:
        self.latest = buffer
        self.writes_completed += 1
        if self.config.mailbox:
            self.status |= STATUS_MAILBOX_FULL | STATUS_WRITE_EVENT
        else:
            self._buffer_no = (self._buffer_no + 1) % 3
            self.status = (self.status & ~0x30) | (self._buffer_no << 4) | STATUS_WRITE_EVENT
