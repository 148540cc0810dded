"""EtherCAT frame layout (ETG.1000.4): Ethernet header, 2-byte EtherCAT header, datagrams.

Datagram: command(1) index(1) address(4: ADP+ADO or 32-bit logical) length word(2: 11-bit
length, bit 14 circulated, bit 15 more datagrams follow) IRQ(2) data(length) WKC(2).
"""
from __future__ import annotations

from cranecat.errors import InputError
import struct
from dataclasses import dataclass

ETHERTYPE_ECAT = 0x88A4
ETHERTYPE_VLAN = 0x8100
ETH_HEADER = 14
ECAT_HEADER = 2
DATAGRAM_HEADER = 10
WKC_SIZE = 2
TYPE_DATAGRAMS = 1
LENGTH_MASK = 0x07FF
MORE_FOLLOWS = 0x8000
CIRCULATED = 0x4000
SOURCE_MAC_RETURNED = 0x02   # set by the first slave's port 0 in the first source-MAC byte

NOP, APRD, APWR, APRW, FPRD, FPWR, FPRW, BRD, BWR, BRW, LRD, LWR, LRW, ARMW, FRMW = range(15)
COMMAND_NAMES = ("NOP", "APRD", "APWR", "APRW", "FPRD", "FPWR", "FPRW", "BRD", "BWR", "BRW",
                 "LRD", "LWR", "LRW", "ARMW", "FRMW")


class FrameError(InputError, ValueError):
    """Malformed EtherCAT frame (dropped, as a real ESC would)."""


class NotDatagrams(FrameError):
    """EtherCAT frame of another type (network variables, mailbox gateway): forwarded as is."""


@dataclass
class DatagramView:
    """Offsets of one datagram inside a frame buffer."""
    header: int        # offset of the command byte
    command: int
    index: int
    length: int

    @property
    def data(self) -> int:
        return self.header + DATAGRAM_HEADER

    @property
    def wkc(self) -> int:
        return self.data + self.length


def ecat_payload_offset(frame: bytes | bytearray) -> int | None:
    """Offset of the EtherCAT header, None when the frame is not EtherCAT."""
    if len(frame) < ETH_HEADER + ECAT_HEADER:
        return None
    ethertype = struct.unpack_from(">H", frame, 12)[0]
    offset = ETH_HEADER
    if ethertype == ETHERTYPE_VLAN and len(frame) >= ETH_HEADER + 4 + ECAT_HEADER:
        ethertype = struct.unpack_from(">H", frame, 16)[0]
        offset += 4
    return offset if ethertype == ETHERTYPE_ECAT else None


def datagrams(frame: bytes | bytearray, ecat_offset: int) -> list[DatagramView]:
    header, = struct.unpack_from("<H", frame, ecat_offset)
    if header >> 12 != TYPE_DATAGRAMS:
        raise NotDatagrams(f"EtherCAT header type {header >> 12} is not 'datagrams'")
    end = ecat_offset + ECAT_HEADER + (header & LENGTH_MASK)
    if end > len(frame):
        raise FrameError("EtherCAT length exceeds frame")
    views, pos = [], ecat_offset + ECAT_HEADER
    while True:
        if pos + DATAGRAM_HEADER + WKC_SIZE > end:
            raise FrameError("truncated datagram")
        command, index, _address, length_word = struct.unpack_from("<BBIH", frame, pos)
        length = length_word & LENGTH_MASK
        if pos + DATAGRAM_HEADER + length + WKC_SIZE > end:
            raise FrameError("datagram data exceeds EtherCAT length")
        views.append(DatagramView(pos, command, index, length))
        pos += DATAGRAM_HEADER + length + WKC_SIZE
        if not length_word & MORE_FOLLOWS:
            return views


def build_frame(datagram_list: list[tuple[int, int, int, bytes]], *, src: bytes = b"\x01" * 6,
                dst: bytes = b"\xff" * 6) -> bytes:
    """(command, index, address32, data) tuples -> Ethernet frame (tests, tools)."""
    body = bytearray()
    for n, (command, index, address, data) in enumerate(datagram_list):
        more = MORE_FOLLOWS if n < len(datagram_list) - 1 else 0
        body += struct.pack("<BBIHH", command, index, address, len(data) | more, 0) + data + b"\x00\x00"
    frame = dst + src + struct.pack(">H", ETHERTYPE_ECAT) + struct.pack("<H", len(body) | TYPE_DATAGRAMS << 12) + body
    return frame.ljust(60, b"\x00")


def parse_reply(frame: bytes) -> list[tuple[int, int, int, bytes, int]]:
    """Frame -> [(command, index, address32, data, wkc)] (tests, tools)."""
    offset = ecat_payload_offset(frame)
    if offset is None:
        raise FrameError("not an EtherCAT frame")
    out = []
    for view in datagrams(frame, offset):
        address, = struct.unpack_from("<I", frame, view.header + 2)
        wkc, = struct.unpack_from("<H", frame, view.wkc)
        out.append((view.command, view.index, address, bytes(frame[view.data:view.wkc]), wkc))
    return out
