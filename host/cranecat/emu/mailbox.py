"""The slave side of the EtherCAT mailbox (ETG.1000.4 §5.6, ETG.1000.6 §5.6): SM0 carries
master -> slave requests, SM1 slave -> master responses, both 1-buffer SyncManagers.

Every mailbox starts with a 6-byte header: length of the data behind it (UINT16), station
address (UINT16), channel/priority (byte 4), type (bits 0-3 of byte 5: 3 = CoE) and a counter
(bits 4-6 of byte 5). Counter rules: 0 = "not counted"; a request whose non-zero counter
equals the previous one is a repetition and is not executed again; the slave numbers its own
mailboxes 1..7, 1, ... A request of a type the slave does not speak gets a mailbox error
(type 0).
"""
from __future__ import annotations

import struct
from collections import deque
from dataclasses import dataclass
from typing import Protocol

HEADER = struct.Struct("<HHBB")
HEADER_BYTES = HEADER.size
TYPE_ERROR, TYPE_AOE, TYPE_EOE, TYPE_COE, TYPE_FOE, TYPE_SOE, TYPE_VOE = 0, 1, 2, 3, 4, 5, 15
# Mailbox error (type 0) detail codes (ETG.1000.6 Table 30)
MBXERR_SYNTAX, MBXERR_UNSUPPORTED_PROTOCOL, MBXERR_INVALID_HEADER = 0x01, 0x02, 0x05
MBXERR_SIZE_TOO_SHORT = 0x06


def counter_of(raw: bytes) -> int:
    return (raw[5] >> 4) & 0x07


def next_counter(counter: int) -> int:
    """1, 2, .., 7, 1, ...: 0 is only the value before the first mailbox."""
    return counter % 7 + 1


def build(mtype: int, counter: int, data: bytes, address: int = 0, channel: int = 0) -> bytes:
    return HEADER.pack(len(data), address, channel & 0x3F, (mtype & 0x0F) | (counter & 0x07) << 4) + data


class MailboxPdi(Protocol):
    """The PDI side of the two mailbox SyncManagers (cranecat.emu.apps.PdiPort)."""
    def read_mailbox(self) -> bytes | None: ...
    def write_mailbox(self, data: bytes) -> bool: ...
    @property
    def mailbox_in_size(self) -> int: ...


class ProtocolHandler(Protocol):
    def handle(self, data: bytes, reply_room: int) -> bytes | list[bytes] | None:
        """Mailbox data (after the 6-byte header) -> response data (a list: several
        mailboxes, e.g. fragments); None: no response."""


@dataclass
class MailboxCounters:
    received: int = 0
    repeated: int = 0           # same counter as the last one: not executed again
    sent: int = 0
    errors: int = 0             # mailbox error replies (unknown type, bad header)


class MailboxEndpoint:
    """Reads requests from SM0, dispatches them by type, queues responses for SM1."""

    def __init__(self, handlers: dict[int, ProtocolHandler]):
        self.handlers = handlers
        self.counters = MailboxCounters()
        self._last_counter = 0
        self._own_counter = 0
        self._outbox: deque[bytes] = deque()

    def reset(self) -> None:
        """INIT: the mailbox is emptied and counting starts over."""
        self._last_counter = 0
        self._own_counter = 0
        self._outbox.clear()

    def service(self, pdi: MailboxPdi) -> None:
        request = pdi.read_mailbox()
        if request is not None:
            self._receive(request, pdi.mailbox_in_size)
        while self._outbox and pdi.write_mailbox(self._outbox[0]):
            self._outbox.popleft()
            self.counters.sent += 1

    def _receive(self, raw: bytes, in_size: int) -> None:
        self.counters.received += 1
        if len(raw) < HEADER_BYTES:
            self._error(MBXERR_SIZE_TOO_SHORT)
            return
        length, _address, _channel, type_byte = HEADER.unpack_from(raw)
        if length > len(raw) - HEADER_BYTES:
            self._error(MBXERR_INVALID_HEADER)
            return
        counter = counter_of(raw)
        if counter and counter == self._last_counter:
            self.counters.repeated += 1
            return
        self._last_counter = counter
        handler = self.handlers.get(type_byte & 0x0F)
        if handler is None:
            self._error(MBXERR_UNSUPPORTED_PROTOCOL)
            return
        reply = handler.handle(raw[HEADER_BYTES:HEADER_BYTES + length], in_size - HEADER_BYTES)
        for data in [reply] if isinstance(reply, bytes) else reply or ():
            self._queue(type_byte & 0x0F, data)

    def _error(self, detail: int) -> None:
        self.counters.errors += 1
        self._queue(TYPE_ERROR, struct.pack("<HH", 0x0001, detail))

    def _queue(self, mtype: int, data: bytes) -> None:
        self._own_counter = next_counter(self._own_counter)
        self._outbox.append(build(mtype, self._own_counter, data))
