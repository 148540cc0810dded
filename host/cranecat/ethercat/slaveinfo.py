"""What a slave on the bus is and how it is mapped (as SOEM's `slaveinfo -map -sdo` shows it).

`read_slave_info(slave, position)` reads, through SOEM, the ESC's own registers (SyncManager
and FMMU set-up, DL status = port links, DC support, the RX error counters 0x0300..0x0313) and
the SII (PDO assignment, mailbox), and turns the PDO entries into offsets in the process
image: the FMMU that serves an SM gives the logical (= process-image) start of its data, the
entries follow in order. `mapping_problems` compares that with the host's PDO layout (the
one generated from esi/slaves.yaml), one line per difference.

Only registers are read (FPRD) and SDO-info is only asked of a slave whose SII announces CoE,
so a scan never changes what a slave does.
"""
from __future__ import annotations

import struct
from dataclasses import asdict, dataclass, field

from cranecat.esi import sii
from cranecat.esi.sii_report import FMMU_NAMES, SM_TYPE_NAMES, mailbox_protocols, type_name

from .errors import EtherCatError
from .siiscan import read_to_end
from .states import state_name

REG_PORT_DESCRIPTOR = 0x0007
REG_ESC_FEATURES = 0x0008
REG_DL_STATUS = 0x0110
REG_AL_STATUS = 0x0130
REG_AL_STATUS_CODE = 0x0134
REG_ERROR_COUNTERS = 0x0300
ERROR_COUNTER_BYTES = 0x14          # 0x0300..0x0313
REG_FMMU = 0x0600
REG_SM = 0x0800
FMMU_BYTES, SM_BYTES = 16, 8
FMMU_COUNT, SM_COUNT = 3, 4          # what a LAN9252 has; registers of absent ones read as 0
FEATURE_DC = 0x0004
FEATURE_DC_64BIT = 0x0008
PORT_KINDS = {0: "not implemented", 1: "not configured", 2: "EBUS", 3: "MII"}
REG_TIMEOUT_US = 20_000
MAILBOX_COE = 0x04


def read_errors() -> tuple[type[BaseException], ...]:
    """What a read from a slave can fail with: such a failure is a finding of the scan."""
    import pysoem

    return (EtherCatError, sii.SiiError, struct.error, pysoem.SdoError, pysoem.SdoInfoError,
            pysoem.MailboxError, pysoem.PacketError, pysoem.WkcError, pysoem.EepromError)


@dataclass
class PortState:
    port: int
    kind: str              # from the port descriptor (0x0007)
    link: bool             # DL status bit 4 + n: physical link
    loop_closed: bool      # DL status bit 8 + 2n
    communication: bool    # DL status bit 9 + 2n: a stable link to a neighbour

    def describe(self) -> str:
        if self.kind == "not implemented":
            return f"{self.port}:-"
        return (f"{self.port}:{self.kind} link {'up' if self.link else 'down'}, "
                f"{'loop closed' if self.loop_closed else 'open'}, "
                f"{'com' if self.communication else 'no com'}")


@dataclass
class ErrorCounters:
    """ESC RX error counters 0x0300..0x0313 (per port 0..3, each a byte, saturating)."""

    invalid_frame: list[int]       # 0x0300 + 2n
    rx_error: list[int]            # 0x0301 + 2n
    forwarded_rx_error: list[int]  # 0x0308 + n
    processing_unit: int           # 0x030C
    pdi: int                       # 0x030D
    pdi_error_code: int            # 0x030E
    lost_link: list[int]           # 0x0310 + n

    @classmethod
    def parse(cls, raw: bytes) -> ErrorCounters:
        return cls(invalid_frame=[raw[2 * n] for n in range(4)], rx_error=[raw[2 * n + 1] for n in range(4)],
                   forwarded_rx_error=list(raw[8:12]), processing_unit=raw[12], pdi=raw[13],
                   pdi_error_code=raw[14], lost_link=list(raw[16:20]))

    @property
    def total(self) -> int:
        return (sum(self.invalid_frame) + sum(self.rx_error) + sum(self.forwarded_rx_error)
                + self.processing_unit + self.pdi + sum(self.lost_link))


@dataclass
class SyncManagerState:
    index: int
    start: int
    length: int
    control: int
    status: int
    activate: int
    type: str              # from the SII SyncM category ("unused" when the SII has none)

    @property
    def enabled(self) -> bool:
        return bool(self.activate & 0x01)


@dataclass
class FmmuState:
    index: int
    logical_start: int
    length: int
    logical_start_bit: int
    logical_end_bit: int
    physical_start: int
    physical_start_bit: int
    direction: int         # 1 read (inputs), 2 write (outputs)
    active: bool
    usage: str             # from the SII FMMU category

    @property
    def direction_name(self) -> str:
        return {1: "read", 2: "write", 3: "read/write"}.get(self.direction, "-")


@dataclass
class MappedEntry:
    """One PDO entry where it sits in the process image."""

    pdo: int
    direction: str          # "inputs" (TxPDO) / "outputs" (RxPDO), the master's view
    index: int
    subindex: int
    name: str
    type: str
    bit_len: int
    image_bit: int          # bit offset in the master's process image (FMMU logical address)
    record_bit: int         # bit offset from the slave's first byte in that direction

    @property
    def is_gap(self) -> bool:
        return self.index == 0

    @staticmethod
    def where(bit: int) -> str:
        return f"{bit // 8}.{bit % 8}"


@dataclass
class OdEntry:
    index: int
    object_code: int
    data_type: int
    name: str
    subentries: list[dict] = field(default_factory=list)


@dataclass
class SlaveInfo:
    position: int
    name: str
    vendor_id: int
    product_code: int
    revision: int
    state: int
    al_status_code: int
    dc_supported: bool = False
    dc_64bit: bool = False
    ports: list[PortState] = field(default_factory=list)
    errors: ErrorCounters | None = None
    sync_managers: list[SyncManagerState] = field(default_factory=list)
    fmmus: list[FmmuState] = field(default_factory=list)
    entries: list[MappedEntry] = field(default_factory=list)
    mailbox: str = "no mailbox"     # "no mailbox" or e.g. "CoE out 0x1000+128 in 0x1080+128"
    has_coe: bool = False
    od: list[OdEntry] | None = None  # None: not read
    sdo_values: list[dict] = field(default_factory=list)   # standard objects by SDO upload
    notes: list[str] = field(default_factory=list)   # what could not be read, and why

    @property
    def soem_index(self) -> int:
        return self.position + 1

    def to_json(self) -> dict:
        out = asdict(self)
        for e, raw in zip(out["entries"], self.entries):
            e["image_offset"] = MappedEntry.where(raw.image_bit)
            e["record_offset"] = MappedEntry.where(raw.record_bit)
            e["index"] = f"0x{raw.index:04X}"
            e["pdo"] = f"0x{raw.pdo:04X}"
        for key in ("vendor_id", "product_code", "revision"):
            out[key] = f"0x{out[key]:08X}"
        out["al_status_code"] = f"0x{self.al_status_code:04X}"
        out["state"] = state_name(self.state)
        for f, raw_f in zip(out["fmmus"], self.fmmus):
            f["direction_name"] = raw_f.direction_name
        return out


def _fprd(slave, address: int, size: int) -> bytes:
    return bytes(slave._fprd(address, size, REG_TIMEOUT_US))


def read_registers(info: SlaveInfo, slave, sii_image: sii.SiiImage | None) -> None:
    """ESC registers: DC support, ports, error counters, SM and FMMU set-up."""
    features = struct.unpack("<H", _fprd(slave, REG_ESC_FEATURES, 2))[0]
    info.dc_supported = bool(features & FEATURE_DC)
    info.dc_64bit = bool(features & FEATURE_DC_64BIT)
    descriptor = _fprd(slave, REG_PORT_DESCRIPTOR, 1)[0]
    dl = struct.unpack("<H", _fprd(slave, REG_DL_STATUS, 2))[0]
    info.ports = [PortState(n, PORT_KINDS[(descriptor >> (2 * n)) & 3], bool(dl >> (4 + n) & 1),
                            bool(dl >> (8 + 2 * n) & 1), bool(dl >> (9 + 2 * n) & 1)) for n in range(4)]
    info.al_status_code = struct.unpack("<H", _fprd(slave, REG_AL_STATUS_CODE, 2))[0]
    info.errors = ErrorCounters.parse(_fprd(slave, REG_ERROR_COUNTERS, ERROR_COUNTER_BYTES))
    sm_types = [s.type for s in sii_image.syncm] if sii_image else []
    fmmu_usage = list(sii_image.fmmu) if sii_image else []
    raw = _fprd(slave, REG_SM, SM_BYTES * SM_COUNT)
    for n in range(SM_COUNT):
        start, length, control, status, activate, _pdi = struct.unpack_from("<HHBBBB", raw, SM_BYTES * n)
        kind = SM_TYPE_NAMES.get(sm_types[n], "?") if n < len(sm_types) else "unused"
        info.sync_managers.append(SyncManagerState(n, start, length, control, status, activate, kind))
    raw = _fprd(slave, REG_FMMU, FMMU_BYTES * FMMU_COUNT)
    for n in range(FMMU_COUNT):
        log, length, sbit, ebit, phys, pbit, direction, act = struct.unpack_from("<IHBBHBBB", raw, FMMU_BYTES * n)
        usage = FMMU_NAMES.get(fmmu_usage[n], "?") if n < len(fmmu_usage) else "unused"
        info.fmmus.append(FmmuState(n, log, length, sbit, ebit, phys, pbit, direction, bool(act & 1), usage))


def place_entries(info: SlaveInfo, sii_image: sii.SiiImage) -> None:
    """PDO entries of the SII at their process-image offsets (needs SM and FMMU registers)."""
    for pdos, direction, fmmu_dir in ((sii_image.rxpdo, "outputs", 2), (sii_image.txpdo, "inputs", 1)):
        used: dict[int, int] = {}          # SM -> bits placed so far
        record = 0
        for pdo in pdos:
            if pdo.sm >= len(info.sync_managers):
                info.notes.append(f"PDO 0x{pdo.index:04X} names SM{pdo.sm}, which the ESC does not have")
                continue
            sm = info.sync_managers[pdo.sm]
            fmmu = next((f for f in info.fmmus if f.active and f.physical_start == sm.start
                         and f.direction & fmmu_dir), None)
            if fmmu is None:
                info.notes.append(f"PDO 0x{pdo.index:04X} (SM{pdo.sm}): no active FMMU maps it")
                continue
            bit = fmmu.logical_start * 8 + fmmu.logical_start_bit + used.get(pdo.sm, 0)
            for e in pdo.entries:
                info.entries.append(MappedEntry(pdo.index, direction, e.index, e.subindex, e.name,
                                                type_name(e.data_type), e.bit_len, bit, record))
                bit += e.bit_len
                record += e.bit_len
            used[pdo.sm] = used.get(pdo.sm, 0) + pdo.bit_len


#: Objects every CoE slave has (ETG.1000.6), read by SDO upload when SDO information is not
#: offered: (index, subindex, name, kind) with kind "u32" or "text".
STANDARD_OBJECTS = (
    (0x1000, 0, "Device type", "u32"),
    (0x1008, 0, "Manufacturer device name", "text"),
    (0x1009, 0, "Manufacturer hardware version", "text"),
    (0x100A, 0, "Manufacturer software version", "text"),
    (0x1018, 1, "Identity: vendor id", "u32"),
    (0x1018, 2, "Identity: product code", "u32"),
    (0x1018, 3, "Identity: revision", "u32"),
    (0x1018, 4, "Identity: serial number", "u32"),
)


def read_standard_objects(info: SlaveInfo, slave) -> None:
    """The standard objects by SDO upload; those the slave refuses are left out."""
    for index, sub, name, kind in STANDARD_OBJECTS:
        try:
            raw = bytes(slave.sdo_read(index, sub))
        except read_errors():       # abort (object absent) or mailbox error: not listed
            continue
        if kind == "u32":
            value = f"0x{int.from_bytes(raw[:4].ljust(4, bytes(1)), 'little'):08X}"
        else:
            value = raw.rstrip(bytes(1)).decode("latin-1", "replace")
        info.sdo_values.append({"index": index, "subindex": sub, "name": name, "value": value})


def read_od(info: SlaveInfo, slave) -> None:
    """The CoE object dictionary through SDO information (pysoem `od`); without SDO
    information, the standard objects by SDO upload."""
    if not info.has_coe:
        return
    try:
        objects = slave.od
    except read_errors() as exc:   # SDO-info is optional in CoE: a finding, not a crash
        info.notes.append(f"no SDO information ({exc}); standard objects read by SDO upload")
        read_standard_objects(info, slave)
        return
    info.od = []
    for obj in objects:
        subs = [{"subindex": i, "name": _text(s.name), "type": type_name(s.data_type),
                 "bit_len": s.bit_length, "access": f"0x{s.obj_access:04X}"}
                for i, s in enumerate(getattr(obj, "entries", ()) or ())]
        info.od.append(OdEntry(obj.index, obj.object_code, obj.data_type, _text(obj.name), subs))


def _text(value) -> str:
    return value.decode("latin-1", "replace") if isinstance(value, bytes | bytearray) else str(value)


def read_sii_info(slave, position: int) -> tuple[SlaveInfo, sii.SiiImage | None]:
    """Identity, state and the SII's mailbox of one pysoem slave (after config_init)."""
    info = SlaveInfo(position, slave.name, slave.man, slave.id, slave.rev, slave.state, slave.al_status)
    image = None
    try:
        image = sii.parse(read_to_end(slave))
    except read_errors() as exc:   # a broken SII is a finding, not a crash
        info.notes.append(f"SII unreadable: {exc}")
    if image is not None:
        rx_off, rx_size, tx_off, tx_size = image.standard_mailbox
        if rx_size or tx_size:
            protos = "/".join(mailbox_protocols(image.mailbox_protocol)) or "no protocol"
            info.mailbox = f"{protos} out 0x{rx_off:04X}+{rx_size} in 0x{tx_off:04X}+{tx_size}"
            info.has_coe = bool(image.mailbox_protocol & MAILBOX_COE)
    return info, image


def read_esc_info(info: SlaveInfo, slave, image: sii.SiiImage | None, *, mapped: bool) -> None:
    """Registers, and (after config_map) the entries at their process-image offsets."""
    info.state, info.al_status_code = slave.state, slave.al_status
    try:
        read_registers(info, slave, image)
    except read_errors() as exc:
        info.notes.append(f"ESC registers unreadable: {exc}")
        return
    if mapped and image is not None:
        place_entries(info, image)


# ---- comparison with the host's layout ------------------------------------------------------

def expected_entries(device_key: str) -> list[tuple[str, str, str, int, int]]:
    """(direction, name, type, record bit offset, bit length) of every YAML entry and bit field,
    as the host codec (cranecat.pdo) reads them."""
    from cranecat.pdo import codec, device_info

    info = device_info(device_key)
    out = []
    for d, direction in (("rx", "outputs"), ("tx", "inputs")):
        if not info[f"{d}_size"]:
            continue
        for f in codec(device_key, d).fields:
            bits = f.get("bits", ())
            if not bits:
                out.append((direction, f["name"], f["type"], 8 * f["offset"], 8 * f["size"]))
            for b in bits:
                out.append((direction, b["name"], b["type"], 8 * f["offset"] + b["shift"], b["width"]))
    return out


def mapping_problems(label: str, device_key: str, info: SlaveInfo) -> list[str]:
    """Differences between the mapped entries and the host's layout, one line each (none for
    a device the host has no PDO layout of)."""
    try:
        want = expected_entries(device_key)
    except KeyError:
        return []
    found = {(e.direction, e.name): e for e in info.entries if not e.is_gap}
    problems = []
    for direction, name, dtype, bit, bit_len in want:
        e = found.pop((direction, name), None)
        if e is None:
            problems.append(f"{label}: {direction} entry {name!r} ({dtype} at "
                            f"{MappedEntry.where(bit)}) is not mapped")
            continue
        if e.type != dtype or e.bit_len != bit_len:
            problems.append(f"{label}: {direction} entry {name!r} is {e.type} ({e.bit_len} bit), "
                            f"the YAML says {dtype} ({bit_len} bit)")
        if e.record_bit != bit:
            problems.append(f"{label}: {direction} entry {name!r} sits at {MappedEntry.where(e.record_bit)}, "
                            f"the host codec reads it at {MappedEntry.where(bit)}")
    for (direction, name), e in found.items():
        problems.append(f"{label}: {direction} entry {name!r} (0x{e.index:04X}:{e.subindex:02X}) "
                        "is mapped but not in the YAML")
    return problems
