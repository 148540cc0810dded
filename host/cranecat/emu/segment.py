"""A line of ESCs processing EtherCAT frames, plus the retransmission memory.

The frame enters slave 0 at port 0, is processed by each reachable slave's processing
unit in line order, and returns from the last reachable one (its port 1 has no link and
is closed). Working counter rules (ETG.1000.4): +1 per slave that read, +1 per slave that
wrote, +3 for a read-write by one slave (LRW: +1 read, +2 write); ARMW/FRMW: +1 for the
reading slave and +1 for each writing slave.
"""
from __future__ import annotations

import struct
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Callable

from . import frame as fr
from .esc import Esc

_AUTO_INCREMENT = {fr.APRD, fr.APWR, fr.APRW, fr.ARMW}
_CONFIGURED = {fr.FPRD, fr.FPWR, fr.FPRW, fr.FRMW}
_BROADCAST = {fr.BRD, fr.BWR, fr.BRW}
_LOGICAL = {fr.LRD, fr.LWR, fr.LRW}
_READS = {fr.APRD, fr.FPRD, fr.BRD}
_WRITES = {fr.APWR, fr.FPWR, fr.BWR}
_READ_WRITES = {fr.APRW, fr.FPRW, fr.BRW}

# A master retransmits a frame (same index, same bytes) when the reply is late; SOEM does
# so immediately, with at most a few other frames in between (other threads). A legitimate
# re-use of an index only comes after the master's index ring wrapped (16 frames in SOEM).
RETRANSMIT_WINDOW_S = 0.1
RETRANSMIT_MAX_FRAMES_BETWEEN = 8


@dataclass
class _Remembered:
    request: bytes
    reply: bytes | None
    at_s: float
    sequence: int


@dataclass
class SegmentStats:
    frames: int = 0
    datagrams: int = 0
    retransmissions: int = 0
    dropped: int = 0
    lost_replies: int = 0
    max_service_us: float = 0.0       # receive -> reply sent, worst frame (set by the server)
    max_stall_us: float = 0.0         # longest the server loop was away from the socket
    by_command: dict[str, int] = field(default_factory=dict)


class Segment:
    def __init__(self, slaves: list[Esc], clock: Callable[[], float] = time.monotonic):
        self.slaves = slaves
        self.clock = clock
        self.break_before: int | None = None      # cable break in front of this position
        self.pulled: set[int] = set()             # E-bus terminals pulled: the coupler closes their port
        self.drop_replies = 0                     # fault injection: lose the next N returning frames
        self.stats = SegmentStats()
        self._history: OrderedDict[int, _Remembered] = OrderedDict()
        self._sequence = 0
        self._update_links()

    # ---------------------------------------------------------------- topology -------
    @property
    def reachable(self) -> list[Esc]:
        """Slaves a frame visits: up to a cable break or a port the master closed."""
        cabled = self.slaves if self.break_before is None else self.slaves[:self.break_before]
        for n, esc in enumerate(cabled):
            if not esc.forwards_downstream:
                cabled = cabled[:n + 1]
                break
        if not self.pulled:
            return cabled
        return [esc for n, esc in enumerate(cabled) if n not in self.pulled]

    def pull(self, position: int) -> None:
        """Take one terminal off its coupler's E-bus: the frame skips it, the slaves behind
        it keep answering (unlike `unplug`, a cable break that cuts everything behind)."""
        self._check_position(position)
        self.pulled.add(position)

    def unplug(self, position: int) -> None:
        self._check_position(position)
        self.break_before = position if self.break_before is None else min(self.break_before, position)
        self._update_links()

    def plug(self, position: int, reset: bool = False) -> None:
        """Reconnect the cable in front of `position` (and everything behind it), or put a
        pulled terminal back."""
        self._check_position(position)
        if position in self.pulled:                # a terminal back on the E-bus
            self.pulled.discard(position)
            if reset:
                self.slaves[position].power_on()
        if self.break_before is not None and self.break_before >= position:
            if reset:
                for esc in self.slaves[self.break_before:]:
                    esc.power_on()
            self.break_before = None
        self._update_links()

    def _check_position(self, position: int) -> None:
        if not 0 <= position < len(self.slaves):
            raise ValueError(f"slave position {position} out of range 0..{len(self.slaves) - 1}")

    def _update_links(self) -> None:
        cabled = len(self.slaves) if self.break_before is None else self.break_before
        for n, esc in enumerate(self.slaves):
            esc.downstream_link = n + 1 < cabled
        self.refresh(self.clock())

    def refresh(self, now_s: float) -> None:
        """Advance time-driven ESC state (watchdogs, EEPROM busy) without a frame."""
        for esc in self.slaves:
            esc.refresh(now_s)

    # ---------------------------------------------------------------- frames ---------
    def handle(self, request: bytes) -> bytes | None:
        """One received Ethernet frame -> reply frame (None: no reply / not EtherCAT)."""
        offset = fr.ecat_payload_offset(request)
        if offset is None:
            return None
        try:
            views = fr.datagrams(request, offset)
        except fr.NotDatagrams:
            if not self.reachable:
                return None
            forwarded = bytearray(request)        # the ESCs pass it through unprocessed
            forwarded[6] |= fr.SOURCE_MAC_RETURNED
            return bytes(forwarded)
        except fr.FrameError:
            self.stats.dropped += 1
            return None
        now = self.clock()
        self._sequence += 1
        remembered = self._history.get(views[0].index)
        if (remembered is not None and remembered.request == request
                and now - remembered.at_s <= RETRANSMIT_WINDOW_S
                and self._sequence - remembered.sequence <= RETRANSMIT_MAX_FRAMES_BETWEEN):
            self.stats.retransmissions += 1
            return remembered.reply            # same answer, no second set of side effects
        reply = self._process(request, views, now)
        self._remember(views[0].index, _Remembered(bytes(request), reply, now, self._sequence))
        if reply is not None and self.drop_replies > 0:
            self.drop_replies -= 1                 # processed, but lost on the way back
            self.stats.lost_replies += 1
            return None
        return reply

    def _remember(self, index: int, entry: _Remembered) -> None:
        self._history.pop(index, None)
        self._history[index] = entry
        while len(self._history) > 256:
            self._history.popitem(last=False)

    def _process(self, request: bytes, views: list[fr.DatagramView], now: float) -> bytes | None:
        chain = self.reachable
        if not chain:
            return None                        # cable break in front of the first slave
        buf = bytearray(request)
        for esc in chain:
            esc.refresh(now)
        for view in views:
            self._process_datagram(buf, view, chain)
        buf[6] |= fr.SOURCE_MAC_RETURNED
        self.stats.frames += 1
        self.stats.datagrams += len(views)
        return bytes(buf)

    def _process_datagram(self, buf: bytearray, view: fr.DatagramView, chain: list[Esc]) -> None:
        command = view.command
        name = fr.COMMAND_NAMES[command] if command < len(fr.COMMAND_NAMES) else f"0x{command:02x}"
        self.stats.by_command[name] = self.stats.by_command.get(name, 0) + 1
        if command == fr.NOP or command >= len(fr.COMMAND_NAMES):
            return
        data = bytearray(buf[view.data:view.wkc])
        wkc, = struct.unpack_from("<H", buf, view.wkc)
        if command in _LOGICAL:
            address, = struct.unpack_from("<I", buf, view.header + 2)
            for esc in chain:
                wkc += esc.logical(command, address, data)
        else:
            adp, ado = struct.unpack_from("<HH", buf, view.header + 2)
            for esc in chain:
                if command in _AUTO_INCREMENT:
                    wkc += _node_access(esc, command, adp == 0, ado, data)
                    adp = (adp + 1) & 0xFFFF
                elif command in _CONFIGURED:
                    wkc += _node_access(esc, command, esc.answers_configured_address(adp), ado, data)
                else:                                     # broadcast: every slave, ADP counts up
                    wkc += _broadcast_access(esc, command, ado, data)
                    adp = (adp + 1) & 0xFFFF
            struct.pack_into("<H", buf, view.header + 2, adp)
        buf[view.data:view.wkc] = data
        struct.pack_into("<H", buf, view.wkc, wkc & 0xFFFF)


def _node_access(esc: Esc, command: int, addressed: bool, ado: int, data: bytearray) -> int:
    """Auto-increment / configured addressing; returns the WKC increment."""
    if command in (fr.ARMW, fr.FRMW):
        if addressed:                         # the reference reads ...
            got = esc.phys_read(ado, len(data))
            if got is None:
                return 0
            data[:] = got
            return 1
        return 1 if esc.phys_write(ado, data) else 0     # ... every other slave writes
    if not addressed:
        return 0
    if command in (fr.APRD, fr.FPRD):
        got = esc.phys_read(ado, len(data))
        if got is None:
            return 0
        data[:] = got
        return 1
    if command in (fr.APWR, fr.FPWR):
        return 1 if esc.phys_write(ado, data) else 0
    got = esc.phys_read(ado, len(data))       # APRW/FPRW: old content out, new content in
    wrote = esc.phys_write(ado, bytes(data))
    if got is not None:
        data[:] = got
    return (1 if got is not None else 0) + (2 if wrote else 0)


def _broadcast_access(esc: Esc, command: int, ado: int, data: bytearray) -> int:
    if command == fr.BWR:
        return 1 if esc.phys_write(ado, data) else 0
    got = esc.phys_read(ado, len(data))
    wrote = esc.phys_write(ado, bytes(data)) if command == fr.BRW else False
    if got is not None:                       # broadcast reads OR into the datagram
        merged = int.from_bytes(data, "little") | int.from_bytes(got, "little")
        data[:] = merged.to_bytes(len(data), "little")
    return (1 if got is not None else 0) + (2 if wrote else 0)
