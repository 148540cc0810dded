"""CANopen over EtherCAT, server side (ETG.1000.6 §5.6.2): an object dictionary and the SDO
services a master uses on it — upload and download, expedited (<= 4 bytes), normal (one
mailbox) and segmented (larger than one mailbox), complete access uploads of byte-sized
entries, the abort codes of ETG.1000.6 Table 41, and SDO information (OD list, object and
entry descriptions; what SOEM's ecx_readODlist / readODdescription / readOE ask).

Mailbox data layout: CoE header (UINT16: number bits 0-8, service bits 12-15), then the SDO
header (command byte, index UINT16, subindex byte) and 4 data bytes. Aborts travel as
service 2 ("SDO request"): SOEM takes a service-3 reply with the request's index as data.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field

from cranecat.esi.datatypes import DATA_TYPES

COE_HEADER = struct.Struct("<H")
SDO = struct.Struct("<BHB")                 # command, index, subindex
SERVICE_EMERGENCY, SERVICE_SDO_REQUEST, SERVICE_SDO_RESPONSE, SERVICE_SDO_INFO = 1, 2, 3, 8

# client command specifiers (bits 5-7 of the command byte)
CCS_DOWNLOAD_SEGMENT, CCS_DOWNLOAD, CCS_UPLOAD, CCS_UPLOAD_SEGMENT, CCS_ABORT = 0, 1, 2, 3, 4
COMPLETE_ACCESS = 0x10
TOGGLE = 0x10

# SDO abort codes
ABORT_TOGGLE = 0x05030000
ABORT_COMMAND = 0x05040001
ABORT_UNSUPPORTED_ACCESS = 0x06010000
ABORT_WRITE_ONLY = 0x06010001
ABORT_READ_ONLY = 0x06010002
ABORT_NO_OBJECT = 0x06020000
ABORT_LENGTH = 0x06070010
ABORT_LENGTH_HIGH = 0x06070012
ABORT_LENGTH_LOW = 0x06070013
ABORT_NO_SUBINDEX = 0x06090011
ABORT_VALUE_RANGE = 0x06090030
ABORT_GENERAL = 0x08000000
ABORT_STATE = 0x08000022

# CoE data-type codes beyond the PDO types of cranecat.esi.datatypes
VISIBLE_STRING, OCTET_STRING = 0x0009, 0x000A
OBJECT_VAR, OBJECT_ARRAY, OBJECT_RECORD = 7, 8, 9

_BY_CODE = {t.coe_code: t for t in DATA_TYPES.values()}


def type_code(name: str) -> int:
    return {"VISIBLE_STRING": VISIBLE_STRING, "OCTET_STRING": OCTET_STRING}.get(name) or DATA_TYPES[name].coe_code


def sdo_size(code: int, bit_len: int) -> int:
    """Bytes of one entry in an SDO transfer (bit types travel as one byte)."""
    return max(1, (bit_len + 7) // 8)


@dataclass
class OdEntry:
    subindex: int
    name: str
    data_type: int              # CoE code
    bit_len: int
    value: bytes
    access: str = "ro"          # ro | rw | rw_preop (writable only in PREOP)
    signed: bool = False

    @property
    def is_string(self) -> bool:
        return self.data_type in (VISIBLE_STRING, OCTET_STRING)

    def set_int(self, number: int) -> None:
        size = sdo_size(self.data_type, self.bit_len)
        self.value = int(number).to_bytes(size, "little", signed=self.signed)

    def as_int(self) -> int:
        return int.from_bytes(self.value, "little", signed=self.signed)


@dataclass
class OdObject:
    index: int
    name: str
    code: int = OBJECT_VAR
    entries: dict[int, OdEntry] = field(default_factory=dict)


class ObjectDictionary:
    def __init__(self) -> None:
        self.objects: dict[int, OdObject] = {}

    def var(self, index: int, name: str, type_name: str, value, access: str = "ro") -> OdEntry:
        obj = self.objects.setdefault(index, OdObject(index, name, OBJECT_VAR))
        return self._add(obj, 0, name, type_name, value, access)

    def record(self, index: int, name: str, entries: list[tuple[int, str, str, object, str]],
               code: int = OBJECT_RECORD) -> OdObject:
        """entries: (subindex, name, type name, value, access); subindex 0 (count) is added."""
        obj = OdObject(index, name, code)
        self.objects[index] = obj
        self._add(obj, 0, "SubIndex 000", "USINT", max((e[0] for e in entries), default=0), "ro")
        for sub, ename, tname, value, access in entries:
            self._add(obj, sub, ename, tname, value, access)
        return obj

    @staticmethod
    def _add(obj: OdObject, sub: int, name: str, type_name: str, value, access: str) -> OdEntry:
        code = type_code(type_name)
        if code in (VISIBLE_STRING, OCTET_STRING):
            raw = value.encode("ascii") if isinstance(value, str) else bytes(value)
            entry = OdEntry(sub, name, code, 8 * len(raw), raw, access)
        else:
            dtype = _BY_CODE[code]
            entry = OdEntry(sub, name, code, dtype.bits, b"", access, dtype.signed)
            entry.set_int(int(value))
        obj.entries[sub] = entry
        return entry

    def entry(self, index: int, sub: int) -> OdEntry:
        return self.objects[index].entries[sub]


@dataclass
class SdoCounters:
    uploads: int = 0            # completed upload services (expedited, normal or segmented)
    downloads: int = 0
    aborts: int = 0
    upload_segments: int = 0
    download_segments: int = 0
    info_requests: int = 0
    objects_read: set = field(default_factory=set)

    def summary(self) -> str:
        read = ",".join(f"0x{i:04X}" for i in sorted(self.objects_read))
        return (f"sdo_uploads={self.uploads} sdo_downloads={self.downloads} sdo_aborts={self.aborts}"
                f" sdo_segments={self.upload_segments + self.download_segments} sdo_read={read or '-'}")


class SdoAbort(Exception):
    def __init__(self, code: int):
        self.code = code


@dataclass
class _Transfer:
    index: int
    sub: int
    data: bytearray
    size: int = 0               # download: announced size
    toggle: int = 0


class SdoServer:
    """The CoE protocol handler of a MailboxEndpoint. `state()` returns the AL state
    (2 PREOP, 4 SAFEOP, 8 OP) for state-dependent write access."""

    def __init__(self, od: ObjectDictionary, state=lambda: 2, on_write=None):
        self.od = od
        self.state = state
        self.on_write = on_write or (lambda index, sub: None)
        self.counters = SdoCounters()
        self._upload: _Transfer | None = None
        self._download: _Transfer | None = None

    # ------------------------------------------------------------------ dispatch -----
    def handle(self, data: bytes, reply_room: int) -> bytes | list[bytes] | None:
        if len(data) < 2:
            return None
        service = COE_HEADER.unpack_from(data)[0] >> 12
        if service == SERVICE_SDO_INFO:
            self.counters.info_requests += 1
            return self._info(data, reply_room)
        if service != SERVICE_SDO_REQUEST or len(data) < 2 + SDO.size:
            return None
        command, index, sub = SDO.unpack_from(data, 2)
        try:
            return self._sdo(command, index, sub, data, reply_room)
        except SdoAbort as abort:
            self._upload = self._download = None
            self.counters.aborts += 1
            return self._abort_frame(index, sub, abort.code)

    def _sdo(self, command: int, index: int, sub: int, data: bytes, room: int) -> bytes | None:
        ccs = command >> 5
        if ccs == CCS_UPLOAD:
            return self._upload_init(command, index, sub, room)
        if ccs == CCS_UPLOAD_SEGMENT:
            return self._upload_segment(command, room)
        if ccs == CCS_DOWNLOAD:
            return self._download_init(command, index, sub, data)
        if ccs == CCS_DOWNLOAD_SEGMENT:
            return self._download_segment(command, data)
        if ccs == CCS_ABORT:
            self._upload = self._download = None       # the master gave up: nothing to answer
            return None
        raise SdoAbort(ABORT_COMMAND)

    @staticmethod
    def _response(command: int, index: int, sub: int, payload: bytes = b"") -> bytes:
        return COE_HEADER.pack(SERVICE_SDO_RESPONSE << 12) + SDO.pack(command, index, sub) + payload

    @staticmethod
    def _abort_frame(index: int, sub: int, code: int) -> bytes:
        return (COE_HEADER.pack(SERVICE_SDO_REQUEST << 12) + SDO.pack(CCS_ABORT << 5, index, sub)
                + struct.pack("<I", code))

    # ------------------------------------------------------------------ upload -------
    def _lookup(self, index: int, sub: int) -> OdEntry:
        obj = self.od.objects.get(index)
        if obj is None:
            raise SdoAbort(ABORT_NO_OBJECT)
        entry = obj.entries.get(sub)
        if entry is None:
            raise SdoAbort(ABORT_NO_SUBINDEX)
        return entry

    def _read_value(self, index: int, sub: int, complete: bool) -> bytes:
        if not complete:
            return bytes(self._lookup(index, sub).value)
        obj = self.od.objects.get(index)
        if obj is None:
            raise SdoAbort(ABORT_NO_OBJECT)
        if sub > 1:
            raise SdoAbort(ABORT_UNSUPPORTED_ACCESS)
        count = obj.entries[0].as_int() if 0 in obj.entries else 0
        subs = [s for s in sorted(obj.entries) if 1 <= s <= count]
        if any(obj.entries[s].bit_len % 8 for s in subs):
            raise SdoAbort(ABORT_UNSUPPORTED_ACCESS)    # bit-packed records: not offered
        head = struct.pack("<BB", count, 0) if sub == 0 else b""   # SI0 travels as 16 bit
        return head + b"".join(obj.entries[s].value for s in subs)

    def _upload_init(self, command: int, index: int, sub: int, room: int) -> bytes:
        self._upload = None
        value = self._read_value(index, sub, bool(command & COMPLETE_ACCESS))
        self.counters.objects_read.add(index)
        ca = command & COMPLETE_ACCESS
        if len(value) <= 4 and not ca:
            self.counters.uploads += 1
            return self._response(0x43 | (4 - len(value)) << 2, index, sub, value.ljust(4, b"\x00"))
        fits = room - 10                               # CoE 2 + SDO 4 + complete size 4
        if len(value) <= fits:
            self.counters.uploads += 1
            return self._response(0x41 | ca, index, sub, struct.pack("<I", len(value)) + value)
        self._upload = _Transfer(index, sub, bytearray(value[fits:]))
        return self._response(0x41 | ca, index, sub, struct.pack("<I", len(value)) + value[:fits])

    def _upload_segment(self, command: int, room: int) -> bytes:
        transfer = self._upload
        if transfer is None:
            raise SdoAbort(ABORT_COMMAND)
        if (command & TOGGLE) != transfer.toggle:
            raise SdoAbort(ABORT_TOGGLE)
        self.counters.upload_segments += 1
        room -= 3                                      # CoE header + command byte
        chunk = bytes(transfer.data[:room])
        del transfer.data[:room]
        last = not transfer.data
        unused = 7 - len(chunk) if len(chunk) < 7 else 0
        reply = COE_HEADER.pack(SERVICE_SDO_RESPONSE << 12) + bytes(
            [transfer.toggle | unused << 1 | (1 if last else 0)]) + chunk.ljust(7, b"\x00")
        transfer.toggle ^= TOGGLE
        if last:
            self._upload = None
            self.counters.uploads += 1
        return reply

    # ------------------------------------------------------------------ SDO information
    # Header after the CoE word: opcode (bit 7 = more fragments follow), reserved, fragments
    # left (UINT16). 1/2 OD list, 3/4 object description, 5/6 entry description, 7 error.

    def _info(self, data: bytes, room: int) -> bytes | list[bytes] | None:
        if len(data) < 6:
            return None
        opcode = data[2] & 0x7F
        body = data[6:]
        try:
            if opcode == 0x01 and len(body) >= 2:
                return self._od_list(struct.unpack_from("<H", body)[0], room)
            if opcode == 0x03 and len(body) >= 2:
                return self._object_description(struct.unpack_from("<H", body)[0])
            if opcode == 0x05 and len(body) >= 4:
                index, sub, _value_info = struct.unpack_from("<HBB", body)
                return self._entry_description(index, sub)
        except SdoAbort as abort:
            return self._info_frame(0x07, struct.pack("<I", abort.code))
        return self._info_frame(0x07, struct.pack("<I", ABORT_COMMAND))

    @staticmethod
    def _info_frame(opcode: int, payload: bytes, fragments_left: int = 0) -> bytes:
        return (COE_HEADER.pack(SERVICE_SDO_INFO << 12)
                + struct.pack("<BBH", opcode | (0x80 if fragments_left else 0), 0, fragments_left) + payload)

    def _od_list(self, list_type: int, room: int) -> list[bytes]:
        indices = sorted(self.od.objects)
        if list_type == 0x00:                          # numbers of objects per list type
            return [self._info_frame(0x02, struct.pack("<H5H", 0, len(indices), 0, len(self._mappable()), 0, 0))]
        if list_type == 0x03:
            indices = self._mappable()
        elif list_type != 0x01:
            indices = []
        words = [list_type] + indices                  # the list type leads the first fragment
        per_frame = (room - 6) // 2
        chunks = [words[n:n + per_frame] for n in range(0, len(words), per_frame)] or [[list_type]]
        return [self._info_frame(0x02, struct.pack(f"<{len(c)}H", *c), len(chunks) - 1 - n)
                for n, c in enumerate(chunks)]

    def _mappable(self) -> list[int]:
        return [i for i in sorted(self.od.objects) if 0x6000 <= i < 0x8000]

    def _object_description(self, index: int) -> bytes:
        obj = self.od.objects.get(index)
        if obj is None:
            raise SdoAbort(ABORT_NO_OBJECT)
        max_sub = obj.entries[0].as_int() if obj.code != OBJECT_VAR else 0
        first = obj.entries.get(1) if obj.code != OBJECT_VAR else obj.entries[0]
        data_type = first.data_type if first is not None and obj.code != OBJECT_RECORD else 0
        return self._info_frame(0x04, struct.pack("<HHBB", index, data_type, max_sub, obj.code)
                                + obj.name.encode("ascii", "replace"))

    def _entry_description(self, index: int, sub: int) -> bytes:
        entry = self._lookup(index, sub)
        access = {"ro": 0x07, "rw": 0x3F, "rw_preop": 0x0F}[entry.access]
        if 0x6000 <= index < 0x8000:
            access |= 0x80                             # TxPDO mappable
        return self._info_frame(0x06, struct.pack("<HBBHHH", index, sub, 0, entry.data_type, entry.bit_len, access)
                                + entry.name.encode("ascii", "replace"))

    # ------------------------------------------------------------------ download -----
    def _writable(self, index: int, sub: int) -> OdEntry:
        entry = self._lookup(index, sub)
        if entry.access == "ro":
            raise SdoAbort(ABORT_READ_ONLY)
        if entry.access == "rw_preop" and self.state() != 2:
            raise SdoAbort(ABORT_STATE)
        return entry

    def _download_init(self, command: int, index: int, sub: int, data: bytes) -> bytes:
        self._download = None
        if command & COMPLETE_ACCESS:
            self._lookup(index, sub)
            raise SdoAbort(ABORT_UNSUPPORTED_ACCESS)
        entry = self._writable(index, sub)
        if command & 0x02:                             # expedited
            n = 4 - ((command >> 2) & 0x03) if command & 0x01 else 4
            self._store(entry, index, sub, bytes(data[6:6 + n]))
            return self._response(0x60, index, sub, bytes(4))
        size, = struct.unpack_from("<I", data, 6)
        payload = bytes(data[10:10 + size])
        if len(payload) >= size:
            self._store(entry, index, sub, payload)
            return self._response(0x60, index, sub, bytes(4))
        self._download = _Transfer(index, sub, bytearray(payload), size)
        return self._response(0x60, index, sub, bytes(4))

    def _download_segment(self, command: int, data: bytes) -> bytes:
        transfer = self._download
        if transfer is None:
            raise SdoAbort(ABORT_COMMAND)
        if (command & TOGGLE) != transfer.toggle:
            raise SdoAbort(ABORT_TOGGLE)
        self.counters.download_segments += 1
        chunk = bytes(data[3:])
        if len(chunk) <= 7:
            chunk = chunk[:7 - ((command >> 1) & 0x07)]
        transfer.data += chunk
        reply = COE_HEADER.pack(SERVICE_SDO_RESPONSE << 12) + bytes([0x20 | transfer.toggle]) + bytes(7)
        transfer.toggle ^= TOGGLE
        if command & 0x01:                             # last segment
            self._download = None
            entry = self._writable(transfer.index, transfer.sub)
            self._store(entry, transfer.index, transfer.sub, bytes(transfer.data[:transfer.size]))
        return reply

    def _store(self, entry: OdEntry, index: int, sub: int, raw: bytes) -> None:
        size = len(entry.value) if entry.is_string else sdo_size(entry.data_type, entry.bit_len)
        if entry.is_string:
            if len(raw) > size:
                raise SdoAbort(ABORT_LENGTH_HIGH)
            raw = raw.ljust(size, b"\x00")
        elif len(raw) != size:
            raise SdoAbort(ABORT_LENGTH_HIGH if len(raw) > size else ABORT_LENGTH_LOW)
        if not entry.is_string and entry.bit_len < 8 and raw[0] >> entry.bit_len:
            raise SdoAbort(ABORT_VALUE_RANGE)
        entry.value = raw
        self.counters.downloads += 1
        self.on_write(index, sub)
