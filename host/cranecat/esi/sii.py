"""SII (EEPROM) images: encode a Device, parse an image back (ETG.1000.6 / ETG.2010).

Layout: words 0..6 ESC configuration (ConfigData), word 7 CRC-8 (poly 0x07, init 0xFF,
over bytes 0..13), identity at words 8..15, mailbox words, size word 0x3E
(EEPROM KiBit - 1), version word 0x3F, then categories from word 0x40: Strings(10),
General(30), FMMU(40), SyncM(41), TxPDO(50), RxPDO(51), DC(60), end marker 0xFFFF,
0xFF padding. Every multi-byte value is little-endian.

This module is the one home of the SII layout: the master side (cranecat.ethercat.eeprom,
siiscan) and the emulated ESC (cranecat.emu.sii, `parse(..., lenient=True)`) use it too.
"""
from __future__ import annotations

from cranecat.errors import InputError
import struct
from dataclasses import dataclass, field

from cranecat.esi.model import FMMU_USAGE, PHYSICS_PORT_CODES, Device, Pdo, Segment

CAT_STRINGS, CAT_GENERAL, CAT_FMMU, CAT_SYNCM = 10, 30, 40, 41
CAT_TXPDO, CAT_RXPDO, CAT_DC, CAT_END = 50, 51, 60, 0xFFFF
CAT_DATATYPES, CAT_FMMUX, CAT_SYNCUNIT = 20, 42, 43      # known by name; not written here
CATEGORY_NAMES = {CAT_STRINGS: "Strings", CAT_DATATYPES: "DataTypes", CAT_GENERAL: "General",
                  CAT_FMMU: "FMMU", CAT_SYNCM: "SyncM", CAT_FMMUX: "FMMUX", CAT_SYNCUNIT: "SyncUnit",
                  CAT_TXPDO: "TxPDO", CAT_RXPDO: "RxPDO", CAT_DC: "DC"}
CATEGORIES_START = 0x80           # byte offset of word 0x40
HEADER_CRC_BYTES = 14             # the CRC covers bytes 0..13 and sits in byte 14
IDENTITY_OFFSET = 0x10            # vendor id, product code, revision, serial (words 8..15)
IDENTITY_END = IDENTITY_OFFSET + 16
SII_VERSION = 1
GENERAL_BYTES = 32
PDO_FLAG_MANDATORY, PDO_FLAG_FIXED = 0x0001, 0x0010

_SM = struct.Struct("<HHBBBB")            # start, length, control, status, enable, type
_PDO_HEAD = struct.Struct("<HBBBBH")      # index, entries, sm, dc sync, name idx, flags
_PDO_ENTRY = struct.Struct("<HBBBBH")     # index, subindex, name idx, data type, bit len, flags
_DC = struct.Struct("<IIIhHhBB4x")        # cycle0, shift0, shift1, sync1 factor, assign, sync0 factor, name, desc


class SiiError(InputError, ValueError):
    """An image that is not a valid SII (truncated category, bad size, ...)."""


def crc8(data: bytes) -> int:
    """CRC-8 of the SII header: polynomial x^8+x^2+x+1 (0x07), initial value 0xFF."""
    crc = 0xFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


def header_crc_ok(image: bytes) -> bool:
    """Whether byte 14 holds the CRC-8 of bytes 0..13 (what an ESC checks before it loads
    the configuration area)."""
    return len(image) > HEADER_CRC_BYTES and crc8(image[:HEADER_CRC_BYTES]) == image[HEADER_CRC_BYTES]


# ---- encoding ------------------------------------------------------------------------------

class _Strings:
    """The Strings category: 1-based indices; index 0 means "no string"."""

    def __init__(self):
        self.items: list[str] = []

    def append(self, text: str) -> int:
        self.items.append(text)
        return len(self.items)

    def intern(self, text: str) -> int:
        if not text:
            return 0
        if text in self.items:
            return self.items.index(text) + 1
        return self.append(text)

    def encode(self) -> bytes:
        out = bytearray([len(self.items)])
        for text in self.items:
            raw = text.encode("ascii")
            if len(raw) > 255:
                raise SiiError(f"SII string longer than 255 bytes: {text[:40]!r}...")
            out += bytes([len(raw)]) + raw
        return bytes(out)


def _category(cat_type: int, data: bytes, pad: int = 0x00) -> bytes:
    if len(data) % 2:
        data += bytes([pad])
    return struct.pack("<HH", cat_type, len(data) // 2) + data


def _pdo_category(pdo: Pdo, strings: _Strings) -> bytes:
    name_idx = strings.intern(pdo.name)
    wire = pdo.wire_entries()
    flags = (PDO_FLAG_MANDATORY if pdo.mandatory else 0) | (PDO_FLAG_FIXED if pdo.fixed else 0)
    data = bytearray(_PDO_HEAD.pack(pdo.index, len(wire), pdo.sm, 0, name_idx, flags))
    for w in wire:
        if w.is_gap:
            data += _PDO_ENTRY.pack(0, 0, 0, 0, w.bit_len, 0)
        else:
            assert w.type is not None           # only gaps have no type
            data += _PDO_ENTRY.pack(w.index, w.subindex, strings.intern(w.name), w.type.coe_code, w.bit_len, 0)
    return bytes(data)


def _general(device: Device, group_idx: int, order_idx: int, name_idx: int, group_name_idx: int) -> bytes:
    ports = 0
    for i, ch in enumerate(device.physics):
        ports |= PHYSICS_PORT_CODES[ch] << (4 * i)
    data = bytearray(GENERAL_BYTES)
    data[0], data[2], data[3] = group_idx, order_idx, name_idx   # [1] image: none
    # [5..11] CoE/FoE/EoE/SoE/DS402/sysman/flags: only the CoE details are ever set here.
    if device.mailbox is not None:
        data[5] = device.mailbox.coe_details
    data[0x0E] = group_name_idx          # second group index (Easy Configurator: group name)
    struct.pack_into("<H", data, 0x10, ports)
    return bytes(data)


def encode(segment: Segment, device: Device) -> bytes:
    """The full EEPROM image (segment.eeprom_bytes long) of `device`."""
    header = bytearray(CATEGORIES_START)
    header[: len(device.config_data)] = device.config_data
    header[HEADER_CRC_BYTES] = crc8(bytes(header[:HEADER_CRC_BYTES]))
    vendor_id = device.vendor_id if device.vendor_id is not None else segment.vendor_id
    struct.pack_into("<IIII", header, IDENTITY_OFFSET, vendor_id, device.product_code, device.revision, 0)
    if device.mailbox is not None:
        mbx = device.mailbox          # bootstrap = standard mailbox (no firmware update here)
        for offset in (0x28, 0x30):
            struct.pack_into("<HHHH", header, offset, mbx.out_start, mbx.out_size, mbx.in_start, mbx.in_size)
        struct.pack_into("<H", header, 0x38, mbx.protocols)
    struct.pack_into("<HH", header, 0x7C, segment.eeprom_bytes * 8 // 1024 - 1, SII_VERSION)

    strings = _Strings()
    # The four General strings are separate entries, as configuration tools write them.
    name_idx = strings.append(device.name)
    group_idx = strings.append(segment.group_type)
    group_name_idx = strings.append(segment.group_name)
    order_idx = strings.append(device.name)
    dc = bytearray()
    for om in device.dc:
        n = strings.intern(om.name)
        d = strings.intern(om.description) if om.description else 0
        dc += _DC.pack(om.cycle_time_sync0, om.shift_time_sync0, om.shift_time_sync1,
                       om.cycle_time_sync1_factor or 0, om.assign_activate,
                       om.cycle_time_sync0_factor or 0, n, d)
    # All PDOs of one direction in one category: SOEM's SII reader only walks the first
    # category of each type.
    pdo_cats = []
    for cat, direction in ((CAT_TXPDO, "tx"), (CAT_RXPDO, "rx")):
        pdos = [p for p in device.all_pdos if p.direction == direction]
        if pdos:
            pdo_cats.append((cat, b"".join(_pdo_category(p, strings) for p in pdos)))

    fmmu = bytes(FMMU_USAGE[u] for u in device.fmmu)
    syncm = b"".join(_SM.pack(sm.start, sm.length, sm.control, 0, int(sm.enable), sm.sii_type)
                     for sm in device.sync_managers)
    body = bytearray()
    body += _category(CAT_STRINGS, strings.encode())
    body += _category(CAT_GENERAL, _general(device, group_idx, order_idx, name_idx, group_name_idx))
    body += _category(CAT_FMMU, fmmu)
    body += _category(CAT_SYNCM, syncm)
    for cat, data in pdo_cats:
        body += _category(cat, data)
    if dc:
        body += _category(CAT_DC, bytes(dc))
    body += struct.pack("<H", CAT_END)
    image = bytes(header) + bytes(body)
    if len(image) > segment.eeprom_bytes:
        raise SiiError(f"{device.name}: SII needs {len(image)} bytes, EEPROM holds {segment.eeprom_bytes}")
    return image + b"\xff" * (segment.eeprom_bytes - len(image))


# ---- parsing -----------------------------------------------------------------------------

@dataclass
class SiiGeneral:
    group_idx: int
    image_idx: int
    order_idx: int
    name_idx: int
    coe_details: int
    foe_details: int
    eoe_details: int
    soe_channels: int
    ds402_channels: int
    sysman_class: int
    flags: int
    current_on_ebus: int
    group_name_idx: int
    physical_port: int
    physical_memory_address: int
    raw: bytes = b""


@dataclass
class SiiSyncManager:
    start: int
    length: int
    control: int
    status: int
    enable: int
    type: int


@dataclass
class SiiPdoEntry:
    index: int
    subindex: int
    name_idx: int
    data_type: int
    bit_len: int
    flags: int
    name: str = ""


@dataclass
class SiiPdo:
    index: int
    sm: int
    dc_sync: int
    name_idx: int
    flags: int
    entries: list[SiiPdoEntry]
    name: str = ""

    @property
    def bit_len(self) -> int:
        return sum(e.bit_len for e in self.entries)


@dataclass
class SiiDcOpMode:
    cycle_time_sync0: int
    shift_time_sync0: int
    shift_time_sync1: int
    sync1_cycle_factor: int
    assign_activate: int
    sync0_cycle_factor: int
    name_idx: int
    desc_idx: int
    name: str = ""
    description: str = ""


@dataclass
class SiiCategory:
    type: int
    offset: int         # byte offset of the category data
    words: int

    @property
    def name(self) -> str:
        return CATEGORY_NAMES.get(self.type, f"0x{self.type:04X}")


@dataclass
class SiiImage:
    config_data: bytes              # words 0..6 (14 bytes)
    crc: int
    crc_ok: bool
    vendor_id: int
    product_code: int
    revision: int
    serial: int
    bootstrap_mailbox: tuple[int, int, int, int]   # rx offset, rx size, tx offset, tx size
    standard_mailbox: tuple[int, int, int, int]
    mailbox_protocol: int
    size_word: int
    version: int
    categories: list[SiiCategory]
    strings: list[str] = field(default_factory=list)   # strings[i - 1] is index i
    general: SiiGeneral | None = None
    fmmu: list[int] = field(default_factory=list)
    syncm: list[SiiSyncManager] = field(default_factory=list)
    txpdo: list[SiiPdo] = field(default_factory=list)
    rxpdo: list[SiiPdo] = field(default_factory=list)
    dc: list[SiiDcOpMode] = field(default_factory=list)
    end_offset: int = 0             # byte offset just after the end marker
    unknown: dict = field(default_factory=dict)    # category type -> raw data

    @property
    def eeprom_bytes(self) -> int:
        return (self.size_word + 1) * 128

    def string(self, index: int, default: str | None = None) -> str:
        """String `index` (1-based; 0 = ""); one outside the Strings category raises
        SiiError, or gives `default` when that is not None."""
        if index == 0:
            return ""
        if not 1 <= index <= len(self.strings):
            if default is not None:
                return default
            raise SiiError(f"string index {index} outside 1..{len(self.strings)}")
        return self.strings[index - 1]

    def category_types(self) -> list[int]:
        return [c.type for c in self.categories]


def _parse_strings(data: bytes, lenient: bool) -> list[str]:
    if not data:
        return []
    count, pos, out = data[0], 1, []
    for _ in range(count):
        if pos >= len(data):
            if lenient:
                break
            raise SiiError("Strings category truncated")
        n = data[pos]
        if pos + 1 + n > len(data) and not lenient:
            raise SiiError("Strings category truncated")
        out.append(data[pos + 1: pos + 1 + n].decode("latin-1"))     # lenient: what is there
        pos += 1 + n
    return out


def _parse_general(data: bytes, lenient: bool) -> SiiGeneral | None:
    if len(data) < 0x14:
        if lenient:
            return None
        raise SiiError(f"General category too short ({len(data)} bytes)")
    b = data
    return SiiGeneral(
        group_idx=b[0], image_idx=b[1], order_idx=b[2], name_idx=b[3],
        coe_details=b[5], foe_details=b[6], eoe_details=b[7], soe_channels=b[8],
        ds402_channels=b[9], sysman_class=b[10], flags=b[11],
        current_on_ebus=struct.unpack_from("<h", b, 0x0C)[0], group_name_idx=b[0x0E],
        physical_port=struct.unpack_from("<H", b, 0x10)[0],
        physical_memory_address=struct.unpack_from("<H", b, 0x12)[0], raw=bytes(b))


def _parse_pdos(data: bytes, lenient: bool) -> list[SiiPdo]:
    pdos, pos = [], 0
    while pos + _PDO_HEAD.size <= len(data):
        index, n, sm, dc_sync, name_idx, flags = _PDO_HEAD.unpack_from(data, pos)
        pos += _PDO_HEAD.size
        if pos + n * _PDO_ENTRY.size > len(data):
            if not lenient:
                raise SiiError(f"PDO {index:#06x}: {n} entries do not fit the category")
            n = (len(data) - pos) // _PDO_ENTRY.size         # the entries that fit
        entries = [SiiPdoEntry(*_PDO_ENTRY.unpack_from(data, pos + i * _PDO_ENTRY.size)) for i in range(n)]
        pos += n * _PDO_ENTRY.size
        pdos.append(SiiPdo(index, sm, dc_sync, name_idx, flags, entries))
    return pdos


def parse(image: bytes, *, lenient: bool = False) -> SiiImage:
    """Parse an SII image (e.g. read from a slave or generated). Raises SiiError.

    lenient=True is for a reader that must take whatever an EEPROM holds (the emulated ESC):
    only an image shorter than the identity words (0x20 bytes) raises. A header cut short
    reads as 0xFF; the category walk stops at type 0, at a header that does not fit and at
    the end of the image; a category running past the end keeps the bytes that are there;
    bit 15 of a category type is ignored; truncated Strings / PDO data keep what fits, a short
    General category is left out (general None) and a string index outside the Strings
    category names "".
    """
    image = bytes(image)
    if len(image) < (IDENTITY_END if lenient else CATEGORIES_START + 2):
        raise SiiError(f"image of {len(image)} bytes is shorter than the SII header")
    size = len(image)
    if lenient and size < CATEGORIES_START:
        image += b"\xff" * (CATEGORIES_START - size)           # header fields past the end
    vendor, product, revision, serial = struct.unpack_from("<IIII", image, IDENTITY_OFFSET)
    size_word, version = struct.unpack_from("<HH", image, 0x7C)
    img = SiiImage(
        config_data=image[:HEADER_CRC_BYTES], crc=image[HEADER_CRC_BYTES],
        crc_ok=header_crc_ok(image),
        vendor_id=vendor, product_code=product, revision=revision, serial=serial,
        bootstrap_mailbox=struct.unpack_from("<HHHH", image, 0x28),
        standard_mailbox=struct.unpack_from("<HHHH", image, 0x30),
        mailbox_protocol=struct.unpack_from("<H", image, 0x38)[0],
        size_word=size_word, version=version, categories=[])
    pos = CATEGORIES_START
    while True:
        if pos + 2 > size:
            if lenient:
                break
            raise SiiError("no end marker (0xFFFF) before the end of the image")
        cat_type = struct.unpack_from("<H", image, pos)[0]
        if cat_type == CAT_END:
            img.end_offset = pos + 2
            break
        if pos + 4 > size:
            if lenient:
                break
            raise SiiError(f"category header at {pos:#x} truncated")
        if lenient:
            if cat_type == 0:
                break
            cat_type &= 0x7FFF
        words = struct.unpack_from("<H", image, pos + 2)[0]
        start, end = pos + 4, pos + 4 + 2 * words
        if end > size and not lenient:
            raise SiiError(f"category {cat_type} at {pos:#x} runs past the image ({words} words)")
        img.categories.append(SiiCategory(cat_type, start, words))
        _store_category(img, cat_type, image[start:min(end, size)], lenient)
        pos = end
    _resolve_names(img, lenient)
    return img


def _store_category(img: SiiImage, cat_type: int, data: bytes, lenient: bool) -> None:
    if cat_type == CAT_STRINGS:
        img.strings = _parse_strings(data, lenient)
    elif cat_type == CAT_GENERAL:
        img.general = _parse_general(data, lenient)
    elif cat_type == CAT_FMMU:
        img.fmmu = list(data)
    elif cat_type == CAT_SYNCM:
        img.syncm = [SiiSyncManager(*_SM.unpack_from(data, i)) for i in range(0, len(data) - len(data) % 8, 8)]
    elif cat_type == CAT_TXPDO:
        img.txpdo += _parse_pdos(data, lenient)
    elif cat_type == CAT_RXPDO:
        img.rxpdo += _parse_pdos(data, lenient)
    elif cat_type == CAT_DC:
        img.dc = [SiiDcOpMode(*_DC.unpack_from(data, i)) for i in range(0, len(data) - len(data) % _DC.size, _DC.size)]
    else:
        img.unknown[cat_type] = data


def _resolve_names(img: SiiImage, lenient: bool) -> None:
    default = "" if lenient else None
    for pdo in img.txpdo + img.rxpdo:
        pdo.name = img.string(pdo.name_idx, default)
        for e in pdo.entries:
            e.name = img.string(e.name_idx, default)
    for om in img.dc:
        om.name, om.description = img.string(om.name_idx, default), img.string(om.desc_idx, default)
