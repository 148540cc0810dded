"""The validated segment model every generator works from (built by cranecat.esi.spec)."""
from __future__ import annotations

from dataclasses import dataclass

from cranecat.esi.datatypes import DataType

# SyncManager kinds: YAML word -> (SII type byte, ESI element text)
SM_KINDS = {
    "mbox_out": (1, "MBoxOut"),
    "mbox_in": (2, "MBoxIn"),
    "outputs": (3, "Outputs"),
    "inputs": (4, "Inputs"),
}
# ESI Physics letter per port -> SII General "physical port" nibble (MII, E-Bus, fast hot connect)
PHYSICS_PORT_CODES = {"Y": 0x1, "K": 0x3, "H": 0x4}
# FMMU usage: ESI text -> SII byte
FMMU_USAGE = {"Outputs": 1, "Inputs": 2, "MBoxState": 3}
DIRECTIONS = ("tx", "rx")
# Slave's view: RxPDO data arrives in an "outputs" SM, TxPDO data leaves through "inputs".
SM_KIND_FOR_DIRECTION = {"rx": "outputs", "tx": "inputs"}


@dataclass(frozen=True)
class BitField:
    name: str
    shift: int
    width: int
    type: DataType
    description: str = ""
    subindex: int | None = None     # CoE subindex; None: next after the previous entry

    @property
    def mask(self) -> int:
        """Mask already shifted into place within the word."""
        return ((1 << self.width) - 1) << self.shift


@dataclass(frozen=True)
class Entry:
    name: str
    type: DataType
    offset: int                     # byte offset in the PDO
    unit: str = ""
    description: str = ""
    min: float | int | None = None
    max: float | int | None = None
    neutral: float | int | None = None
    bits: tuple[BitField, ...] = ()
    subindex: int | None = None     # CoE subindex; None: next after the previous entry

    @property
    def size(self) -> int:
        return self.type.bits // 8

    @property
    def has_limits(self) -> bool:
        return self.min is not None


@dataclass(frozen=True)
class WireEntry:
    """One PDO mapping entry as ESI/SII see it (bit sub-fields expanded, gaps = index 0)."""
    index: int
    subindex: int
    name: str
    type: DataType | None           # None for a gap
    bit_len: int

    @property
    def is_gap(self) -> bool:
        return self.index == 0


@dataclass(frozen=True)
class Pdo:
    direction: str                  # "tx" or "rx"
    index: int
    name: str
    sm: int
    object_index: int
    entries: tuple[Entry, ...]
    fixed: bool = True
    mandatory: bool = True

    @property
    def size(self) -> int:
        return sum(e.size for e in self.entries)

    def wire_entries(self) -> list[WireEntry]:
        out: list[WireEntry] = []
        sub = 0

        def mapped(name: str, dtype: DataType, bit_len: int, subindex: int | None) -> None:
            nonlocal sub
            sub = sub + 1 if subindex is None else subindex
            out.append(WireEntry(self.object_index, sub, name, dtype, bit_len))

        for entry in self.entries:
            if not entry.bits:
                mapped(entry.name, entry.type, entry.type.bits, entry.subindex)
                continue
            pos = 0
            for bit in sorted(entry.bits, key=lambda b: b.shift):
                if bit.shift > pos:  # unused bits travel as an unnamed gap entry
                    out.append(WireEntry(0, 0, "", None, bit.shift - pos))
                mapped(bit.name, bit.type, bit.width, bit.subindex)
                pos = bit.shift + bit.width
            if pos < entry.type.bits:
                out.append(WireEntry(0, 0, "", None, entry.type.bits - pos))
        return out


@dataclass(frozen=True)
class SyncManager:
    index: int
    kind: str
    start: int
    length: int
    control: int
    enable: bool

    @property
    def sii_type(self) -> int:
        return SM_KINDS[self.kind][0]

    @property
    def esi_text(self) -> str:
        return SM_KINDS[self.kind][1]


@dataclass(frozen=True)
class Mailbox:
    """Standard mailbox (SII words 0x18..0x1C) and the CoE details of the General category."""
    out_start: int                  # SM0: master -> slave
    out_size: int
    in_start: int                   # SM1: slave -> master
    in_size: int
    protocols: int                  # SII word 0x1C bits: 0x04 CoE
    coe_details: int = 0            # General byte 5: 0x01 SDO, 0x02 SDO info, 0x04 PDO assign,
                                    # 0x08 PDO config, 0x10 upload at startup, 0x20 complete access


MAILBOX_PROTOCOLS = {"AoE": 0x01, "EoE": 0x02, "CoE": 0x04, "FoE": 0x08, "SoE": 0x10, "VoE": 0x20}
COE_DETAILS = {"sdo": 0x01, "sdo_info": 0x02, "pdo_assign": 0x04, "pdo_config": 0x08,
               "upload_at_startup": 0x10, "complete_access": 0x20}


@dataclass(frozen=True)
class DcOpMode:
    name: str
    description: str
    assign_activate: int
    cycle_time_sync0: int = 0
    cycle_time_sync0_factor: int | None = None   # None: no CycleTimeSync0 element
    shift_time_sync0: int = 0
    cycle_time_sync1: int = 0
    cycle_time_sync1_factor: int | None = None
    shift_time_sync1: int = 0


@dataclass(frozen=True)
class Device:
    key: str
    name: str
    description: str
    product_code: int
    revision: int
    config_data: bytes
    sync_managers: tuple[SyncManager, ...]
    fmmu: tuple[str, ...]
    pdos: dict                     # direction -> Pdo (only directions the device has)
    dc: tuple[DcOpMode, ...]
    position: int
    physics: str = "YY"
    vendor_id: int | None = None    # None: the segment's vendor
    mailbox: Mailbox | None = None
    pdo_list: tuple[Pdo, ...] = ()  # every PDO in SII order when a direction has several

    def pdo(self, direction: str) -> Pdo | None:
        return self.pdos.get(direction)

    @property
    def all_pdos(self) -> tuple[Pdo, ...]:
        return self.pdo_list or tuple(self.pdos[d] for d in ("tx", "rx") if d in self.pdos)


@dataclass(frozen=True)
class Segment:
    source: str
    vendor_id: int
    vendor_name: str
    group_type: str
    group_name: str
    eeprom_bytes: int
    devices: tuple[Device, ...]
    esi_file: str = "cranecat.xml"
    esi_per_device: bool = False
    allow_duplicate_identities: bool = False
    max_pdo_bytes: int = 64

    def device(self, key: str) -> Device:
        for dev in self.devices:
            if dev.key == key:
                return dev
        raise KeyError(key)
