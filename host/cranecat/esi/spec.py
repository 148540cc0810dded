"""Load and validate the PDO contract YAML into a cranecat.esi.model.Segment.

Every problem raises SpecError with `file:line: path: message`; nothing is generated
from a file that fails here. The schema is strict: unknown keys are errors, so typos
cannot silently drop a setting.
"""
from __future__ import annotations

import keyword
import re
from pathlib import Path
from typing import Any

from cranecat.esi.datatypes import DATA_TYPES, WORD_TYPE_NAMES
from cranecat.esi.model import (
    FMMU_USAGE, PHYSICS_PORT_CODES, SM_KIND_FOR_DIRECTION, SM_KINDS,
    BitField, DcOpMode, Device, Entry, Pdo, Segment, SyncManager,
)
from cranecat.esi.yamlsrc import SpecError, YMap, YSeq, load_yaml

IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
FILE_SAFE = re.compile(r"[A-Za-z0-9_.-]+\Z")
C_KEYWORDS = frozenset("""
    auto break case char const continue default do double else enum extern float for goto if
    inline int long register restrict return short signed sizeof static struct switch typedef
    union unsigned void volatile while bool true false class delete new private protected
    public template this throw try catch operator friend virtual namespace using
""".split())
HEADER_BYTES = 14            # SII words 0..6 hold the ESC configuration (ConfigData)
DIRECTION_KEYS = {"txpdo": "tx", "rxpdo": "rx"}
PDO_INDEX_RANGE = {"rx": (0x1600, 0x17FF), "tx": (0x1A00, 0x1BFF)}


class _Ctx:
    """Where we are: file, a readable path (devices[1].txpdo.entries[3]) and a line."""

    def __init__(self, file: str, path: str = "", line: int | None = None):
        self.file, self.path, self.line = file, path, line

    def child(self, container: Any, key: Any, label: str | None = None) -> "_Ctx":
        line: int | None
        if isinstance(container, YMap):
            line = container.line_of(key)
        elif isinstance(container, YSeq):
            line = container.line_of(key)
        else:
            line = self.line
        part = label if label is not None else (f"[{key}]" if isinstance(key, int) else f".{key}")
        return _Ctx(self.file, (self.path + part).lstrip("."), line)

    def error(self, message: str) -> SpecError:
        prefix = f"{self.path}: " if self.path else ""
        return SpecError(prefix + message, self.file, self.line)


# ---- small typed getters -------------------------------------------------------------

def _mapping(value: Any, ctx: _Ctx, allowed: set[str], required: frozenset[str] | set[str] = frozenset()) -> YMap:
    if not isinstance(value, YMap):
        raise ctx.error(f"expected a mapping, got {_kind(value)}")
    for key in value:
        if key not in allowed:
            raise ctx.child(value, key).error(f"unknown key {key!r} (allowed: {', '.join(sorted(allowed))})")
    for key in sorted(required):
        if key not in value:
            raise ctx.error(f"missing required key {key!r}")
    return value


def _sequence(value: Any, ctx: _Ctx, non_empty: bool = True) -> YSeq:
    if not isinstance(value, YSeq):
        raise ctx.error(f"expected a list, got {_kind(value)}")
    if non_empty and not value:
        raise ctx.error("must not be empty")
    return value


def _kind(value: Any) -> str:
    if isinstance(value, YMap):
        return "a mapping"
    if isinstance(value, YSeq):
        return "a list"
    if value is None:
        return "nothing"
    return f"{type(value).__name__} {value!r}"


def _int(m: YMap, key: str, ctx: _Ctx, lo: int, hi: int, default: Any = ...) -> int:
    if key not in m:
        if default is ...:
            raise ctx.error(f"missing required key {key!r}")
        return default
    value, c = m[key], ctx.child(m, key)
    if isinstance(value, bool) or not isinstance(value, int):
        raise c.error(f"expected an integer, got {_kind(value)}")
    if not lo <= value <= hi:
        raise c.error(f"{value:#x} outside {lo:#x}..{hi:#x}" if hi > 255 else f"{value} outside {lo}..{hi}")
    return value


def _str(m: YMap, key: str, ctx: _Ctx, default: Any = ..., pattern: re.Pattern | None = None,
         what: str = "") -> str:
    if key not in m:
        if default is ...:
            raise ctx.error(f"missing required key {key!r}")
        return default
    value, c = m[key], ctx.child(m, key)
    if not isinstance(value, str):
        raise c.error(f"expected a string, got {_kind(value)}")
    if pattern is not None and not pattern.match(value):
        raise c.error(f"{value!r} is not {what}")
    return value


def _sii_text(m: YMap, key: str, ctx: _Ctx, default: Any = ...) -> str:
    """A string that goes into the SII Strings category: printable ASCII, <= 255 bytes."""
    text = _str(m, key, ctx, default)
    if len(text) > 255 or not all(" " <= ch <= "~" for ch in text):
        raise ctx.child(m, key).error(f"{text[:40]!r}: SII strings must be printable ASCII, at most 255 characters")
    return text


def _bool(m: YMap, key: str, ctx: _Ctx, default: bool) -> bool:
    if key not in m:
        return default
    value = m[key]
    if isinstance(value, bool):
        return value
    if value in (0, 1):
        return bool(value)
    raise ctx.child(m, key).error(f"expected true/false, got {_kind(value)}")


def _identifier(m: YMap, key: str, ctx: _Ctx) -> str:
    name = _str(m, key, ctx, pattern=IDENTIFIER, what="a C identifier ([A-Za-z_][A-Za-z0-9_]*)")
    c = ctx.child(m, key)
    if name in C_KEYWORDS or keyword.iskeyword(name):
        raise c.error(f"{name!r} is a reserved word in C/C++/Python")
    if name.startswith("_"):
        raise c.error(f"{name!r}: names starting with '_' are reserved")
    return name


# ---- sections --------------------------------------------------------------------------

def load_segment(path: str | Path) -> Segment:
    """Parse and validate `path`; raises SpecError on any problem."""
    path = Path(path)
    data = load_yaml(path)
    ctx = _Ctx(str(path), "", getattr(data, "line", 1))
    root = _mapping(data, ctx, {"segment", "devices"}, {"segment", "devices"})
    seg_ctx = ctx.child(root, "segment")
    seg = _mapping(root["segment"], seg_ctx,
                   {"vendor", "group", "eeprom_bytes", "esi_file", "esi_per_device",
                    "allow_duplicate_identities", "max_pdo_bytes"},
                   {"vendor", "group"})
    vendor = _mapping(seg["vendor"], seg_ctx.child(seg, "vendor"), {"id", "name"}, {"id", "name"})
    vendor_ctx = seg_ctx.child(seg, "vendor")
    vendor_id = _int(vendor, "id", vendor_ctx, 1, 0xFFFFFFFF)
    group_ctx = seg_ctx.child(seg, "group")
    group = _mapping(seg["group"], group_ctx, {"type", "name"}, {"type", "name"})
    eeprom_bytes = _int(seg, "eeprom_bytes", seg_ctx, 256, 65536, 4096)
    if eeprom_bytes % 128:
        raise seg_ctx.child(seg, "eeprom_bytes").error("must be a multiple of 128 bytes (1 KiBit)")
    max_pdo = _int(seg, "max_pdo_bytes", seg_ctx, 1, 1024, 64)
    allow_dup = _bool(seg, "allow_duplicate_identities", seg_ctx, False)

    dev_ctx = ctx.child(root, "devices")
    dev_list = _sequence(root["devices"], dev_ctx)
    devices = tuple(_device(item, dev_ctx.child(dev_list, i), i, max_pdo)
                    for i, item in enumerate(dev_list))
    _check_unique_devices(devices, dev_list, dev_ctx, vendor_id, allow_dup)
    segment = Segment(
        source=str(path),
        vendor_id=vendor_id,
        vendor_name=_str(vendor, "name", vendor_ctx),
        group_type=_sii_text(group, "type", group_ctx),
        group_name=_sii_text(group, "name", group_ctx),
        eeprom_bytes=eeprom_bytes,
        devices=devices,
        esi_file=_str(seg, "esi_file", seg_ctx, "cranecat.xml", FILE_SAFE, "a plain file name"),
        esi_per_device=_bool(seg, "esi_per_device", seg_ctx, False),
        allow_duplicate_identities=allow_dup,
        max_pdo_bytes=max_pdo,
    )
    _check_generated_names(segment, dev_list, dev_ctx)
    return segment


def _check_unique_devices(devices, dev_list, ctx, vendor_id, allow_dup) -> None:
    seen_keys: dict[str, int] = {}
    seen_names: dict[str, int] = {}
    seen_ids: dict[tuple, int] = {}
    for i, dev in enumerate(devices):
        c = ctx.child(dev_list, i)
        if dev.key in seen_keys:
            raise c.error(f"duplicate device key {dev.key!r} (also devices[{seen_keys[dev.key]}])")
        if dev.name in seen_names:
            raise c.error(f"duplicate device name {dev.name!r} (also devices[{seen_names[dev.name]}])")
        ident = (vendor_id, dev.product_code, dev.revision)
        if ident in seen_ids and not allow_dup:
            raise c.error(
                f"duplicate identity vendor 0x{vendor_id:08X} product 0x{dev.product_code:08X} revision "
                f"0x{dev.revision:08X} (also devices[{seen_ids[ident]}]); SOEM would copy one slave's "
                "configuration onto the other. Give each device its own product_code "
                "(set segment.allow_duplicate_identities: true only to reproduce a legacy segment)")
        seen_keys[dev.key] = i
        seen_names[dev.name] = i
        seen_ids.setdefault(ident, i)


def _device(value: Any, ctx: _Ctx, position: int, max_pdo: int) -> Device:
    m = _mapping(value, ctx,
                 {"key", "name", "description", "product_code", "revision", "config_data",
                  "sync_managers", "fmmu", "rxpdo", "txpdo", "dc", "physics"},
                 {"key", "name", "product_code", "revision", "sync_managers"})
    key = _identifier(m, "key", ctx)
    name = _str(m, "name", ctx, pattern=FILE_SAFE, what="a plain name ([A-Za-z0-9_.-]+)")
    config = _config_data(m, ctx)
    sms_ctx = ctx.child(m, "sync_managers")
    sm_list = _sequence(m["sync_managers"], sms_ctx)
    pdos: dict[str, Pdo] = {}
    for yaml_key, direction in DIRECTION_KEYS.items():
        if yaml_key in m:
            pdos[direction] = _pdo(m[yaml_key], ctx.child(m, yaml_key), direction)
    if not pdos:
        raise ctx.error("a device needs a txpdo or an rxpdo")
    sms = _sync_managers(sm_list, sms_ctx, pdos)
    for direction, pdo in pdos.items():
        pctx = ctx.child(m, next(k for k, d in DIRECTION_KEYS.items() if d == direction))
        _check_pdo_fits(pdo, sms, pctx, max_pdo)
    physics = _str(m, "physics", ctx, "YY")
    if not physics or len(physics) > 4 or any(ch not in PHYSICS_PORT_CODES for ch in physics):
        raise ctx.child(m, "physics").error(f"{physics!r}: one letter per port, each of {''.join(PHYSICS_PORT_CODES)}")
    return Device(
        key=key,
        name=name,
        description=_str(m, "description", ctx, ""),
        product_code=_int(m, "product_code", ctx, 0, 0xFFFFFFFF),
        revision=_int(m, "revision", ctx, 0, 0xFFFFFFFF),
        config_data=config,
        sync_managers=sms,
        fmmu=_fmmu(m, ctx, sms),
        pdos=pdos,
        dc=_dc(m, ctx),
        position=position,
        physics=physics,
    )


def _config_data(m: YMap, ctx: _Ctx) -> bytes:
    text = _str(m, "config_data", ctx, "")
    c = ctx.child(m, "config_data")
    if not re.fullmatch(r"([0-9A-Fa-f]{2})*", text):
        raise c.error(f"{text!r} is not hex bytes (pairs of 0-9A-F)")
    data = bytes.fromhex(text)
    if len(data) > HEADER_BYTES:
        raise c.error(f"{len(data)} bytes; the SII configuration area holds {HEADER_BYTES}")
    return data


def _sync_managers(sm_list: YSeq, ctx: _Ctx, pdos: dict[str, Pdo]) -> tuple[SyncManager, ...]:
    sms = []
    for i, item in enumerate(sm_list):
        c = ctx.child(sm_list, i)
        sm = _mapping(item, c, {"index", "type", "start", "length", "control", "enable"},
                      {"index", "type", "start", "control"})
        index = _int(sm, "index", c, 0, 15)
        if index != i:
            raise c.child(sm, "index").error(f"sync managers must be listed in order 0, 1, ...; expected {i}")
        kind = _str(sm, "type", c)
        if kind not in SM_KINDS:
            raise c.child(sm, "type").error(f"unknown sync manager type {kind!r} (known: {', '.join(SM_KINDS)})")
        # Default length: the byte size of the PDO this SM carries (0 if none / mailbox).
        pdo_size = sum(p.size for p in pdos.values() if p.sm == index)
        sms.append(SyncManager(
            index=index, kind=kind,
            start=_int(sm, "start", c, 0, 0xFFFF),
            length=_int(sm, "length", c, 0, 0xFFFF, pdo_size),
            control=_int(sm, "control", c, 0, 0xFF),
            enable=bool(_int(sm, "enable", c, 0, 1, 1)),
        ))
    for direction, pdo in pdos.items():
        if pdo.sm >= len(sms):
            raise ctx.error(f"{direction}pdo uses sync manager {pdo.sm}, which is not defined")
        want = SM_KIND_FOR_DIRECTION[direction]
        if sms[pdo.sm].kind != want:
            raise ctx.child(sm_list, pdo.sm).error(
                f"carries the {direction}pdo, so its type must be {want!r}, not {sms[pdo.sm].kind!r}")
    return tuple(sms)


def _check_pdo_fits(pdo: Pdo, sms, ctx: _Ctx, max_pdo: int) -> None:
    if pdo.size > max_pdo:
        raise ctx.error(f"{pdo.size} bytes; a PDO direction may hold at most {max_pdo} bytes")
    sm = sms[pdo.sm]
    if sm.length and pdo.size > sm.length:
        raise ctx.error(f"{pdo.size} bytes do not fit sync manager {sm.index} (length {sm.length})")


def _fmmu(m: YMap, ctx: _Ctx, sms) -> tuple[str, ...]:
    if "fmmu" not in m:
        # One FMMU per process-data sync manager, in SM order (what configuration tools emit).
        return tuple(sm.esi_text for sm in sms if sm.kind in ("outputs", "inputs"))
    c = ctx.child(m, "fmmu")
    items = _sequence(m["fmmu"], c)
    for i, usage in enumerate(items):
        if usage not in FMMU_USAGE:
            raise c.child(items, i).error(f"unknown FMMU usage {usage!r} (known: {', '.join(FMMU_USAGE)})")
    return tuple(items)


def _dc(m: YMap, ctx: _Ctx) -> tuple[DcOpMode, ...]:
    if "dc" not in m:
        return ()
    c = ctx.child(m, "dc")
    modes = []
    items = _sequence(m["dc"], c)
    times = 0x7FFFFFFF          # ns; the ESI schema types these as xs:int
    for i, item in enumerate(items):
        ic = c.child(items, i)
        om = _mapping(item, ic, {"name", "description", "assign_activate", "cycle_time_sync0",
                                 "cycle_time_sync0_factor", "shift_time_sync0", "cycle_time_sync1",
                                 "cycle_time_sync1_factor", "shift_time_sync1"}, {"name", "assign_activate"})
        name = _sii_text(om, "name", ic)
        modes.append(DcOpMode(
            name=name,
            description=_sii_text(om, "description", ic, name),
            assign_activate=_int(om, "assign_activate", ic, 0, 0xFFFF),
            cycle_time_sync0=_int(om, "cycle_time_sync0", ic, 0, times, 0),
            cycle_time_sync0_factor=_int(om, "cycle_time_sync0_factor", ic, -32768, 32767, None),
            shift_time_sync0=_int(om, "shift_time_sync0", ic, 0, times, 0),
            cycle_time_sync1=_int(om, "cycle_time_sync1", ic, 0, times, 0),
            cycle_time_sync1_factor=_int(om, "cycle_time_sync1_factor", ic, -32768, 32767, None),
            shift_time_sync1=_int(om, "shift_time_sync1", ic, 0, times, 0),
        ))
    return tuple(modes)


MAX_PDO_ENTRIES = 255


def _pdo(value: Any, ctx: _Ctx, direction: str) -> Pdo:
    m = _mapping(value, ctx, {"index", "name", "sm", "object", "entries", "fixed", "mandatory"},
                 {"index", "name", "sm", "object", "entries"})
    lo, hi = PDO_INDEX_RANGE[direction]
    index = _int(m, "index", ctx, lo, hi)
    ectx = ctx.child(m, "entries")
    items = _sequence(m["entries"], ectx)
    entries: list[Entry] = []
    names: dict[str, str] = {}        # every name in this PDO (entries and bits) -> where
    offset = 0
    for i, item in enumerate(items):
        entry = _entry(item, ectx.child(items, i), offset, names)
        entries.append(entry)
        offset += entry.size
    pdo = Pdo(
        direction=direction, index=index, name=_sii_text(m, "name", ctx),
        sm=_int(m, "sm", ctx, 0, 15), object_index=_int(m, "object", ctx, 1, 0xFFFF),
        entries=tuple(entries), fixed=_bool(m, "fixed", ctx, True), mandatory=_bool(m, "mandatory", ctx, True),
    )
    mapped = len(pdo.wire_entries())
    if mapped > MAX_PDO_ENTRIES:      # the SII PDO category counts its entries in one byte
        raise ectx.error(f"{mapped} mapped entries (bit fields and gaps included); "
                         f"an SII PDO holds at most {MAX_PDO_ENTRIES}")
    return pdo


def _claim_name(name: str, names: dict[str, str], ctx: _Ctx) -> None:
    if name in names:
        raise ctx.error(f"duplicate name {name!r} (also {names[name]})")
    upper = {n.upper(): n for n in names}
    if name.upper() in upper:
        raise ctx.error(f"{name!r} and {upper[name.upper()]!r} give the same C macro name")
    names[name] = ctx.path


def _type(m: YMap, ctx: _Ctx, default: str | None = None):
    tname = _str(m, "type", ctx, default if default is not None else ...)
    dtype = DATA_TYPES.get(tname)
    if dtype is None:
        raise ctx.child(m, "type").error(f"unknown type {tname!r} (known: {', '.join(DATA_TYPES)})")
    return dtype


def _entry(value: Any, ctx: _Ctx, offset: int, names: dict[str, str]) -> Entry:
    m = _mapping(value, ctx, {"name", "type", "unit", "description", "min", "max", "neutral", "bits",
                              "subindex"}, {"name", "type"})
    name = _identifier(m, "name", ctx)
    _claim_name(name, names, ctx.child(m, "name"))
    dtype = _type(m, ctx)
    if dtype.is_bit_type:
        raise ctx.child(m, "type").error(
            f"{dtype.name} is a bit type; put BOOL/BITn fields under `bits:` of an unsigned word "
            f"({', '.join(t for t in WORD_TYPE_NAMES if not DATA_TYPES[t].signed)})")
    bits: tuple[BitField, ...] = ()
    if "bits" in m:
        if dtype.signed or dtype.kind != "int":
            raise ctx.child(m, "bits").error(f"bit fields need an unsigned integer word, not {dtype.name}")
        bits = _bits(m["bits"], ctx.child(m, "bits"), dtype, names)
    lim = _limits(m, ctx, dtype)
    if lim and bits:
        raise ctx.error("a word with bit fields cannot have min/max/neutral")
    unit = _str(m, "unit", ctx, "")
    if not all(" " <= ch <= "~" for ch in unit) or "*/" in unit:
        raise ctx.child(m, "unit").error(f"{unit!r}: a unit is one line of printable ASCII")
    return Entry(name=name, type=dtype, offset=offset, unit=unit,
                 description=_str(m, "description", ctx, ""), bits=bits,
                 subindex=_int(m, "subindex", ctx, 1, 0xFF, None),
                 **(dict(zip(("min", "max", "neutral"), lim)) if lim else {}))


def _limits(m: YMap, ctx: _Ctx, dtype) -> tuple | None:
    given = [k for k in ("min", "max", "neutral") if k in m]
    if not given:
        return None
    if len(given) != 3:
        missing = [k for k in ("min", "max", "neutral") if k not in m]
        raise ctx.error(f"limits need min, max and neutral together; missing {', '.join(missing)}")
    if dtype.kind == "int":
        lo, hi = (-(1 << (dtype.bits - 1)), (1 << (dtype.bits - 1)) - 1) if dtype.signed else (0, (1 << dtype.bits) - 1)
    vals = []
    for key in ("min", "max", "neutral"):
        v, c = m[key], ctx.child(m, key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (dtype.kind == "int" and not isinstance(v, int)):
            raise c.error(f"expected {'an integer' if dtype.kind == 'int' else 'a number'}, got {_kind(v)}")
        if dtype.kind == "int" and not lo <= v <= hi:
            raise c.error(f"{v} outside the {dtype.name} range {lo}..{hi}")
        vals.append(v)
    vmin, vmax, neutral = vals
    if vmin > vmax:
        raise ctx.child(m, "min").error(f"min {vmin} > max {vmax}")
    if not vmin <= neutral <= vmax:
        raise ctx.child(m, "neutral").error(f"neutral {neutral} outside limits {vmin}..{vmax}")
    return vmin, vmax, neutral


def _bits(value: Any, ctx: _Ctx, word, names: dict[str, str]) -> tuple[BitField, ...]:
    items = _sequence(value, ctx)
    fields: list[BitField] = []
    for i, item in enumerate(items):
        c = ctx.child(items, i)
        m = _mapping(item, c, {"name", "bit", "type", "description", "subindex"}, {"name", "bit"})
        name = _identifier(m, "name", c)
        _claim_name(name, names, c.child(m, "name"))
        dtype = _type(m, c, "BOOL")
        if not dtype.is_bit_type:
            raise c.child(m, "type").error(f"bit fields are BOOL or BIT1..BIT8, not {dtype.name}")
        shift = _int(m, "bit", c, 0, 63)
        if shift + dtype.bits > word.bits:
            raise c.child(m, "bit").error(
                f"bits {shift}..{shift + dtype.bits - 1} exceed the {word.bits}-bit {word.name} word")
        new = BitField(name=name, shift=shift, width=dtype.bits, type=dtype, description=_str(m, "description", c, ""),
                       subindex=_int(m, "subindex", c, 1, 0xFF, None))
        for old in fields:
            if new.mask & old.mask:
                raise c.child(m, "bit").error(
                    f"{name!r} overlaps {old.name!r} (bits {old.shift}..{old.shift + old.width - 1})")
        fields.append(new)
    return tuple(fields)


def _check_generated_names(segment: Segment, dev_list: YSeq, ctx: _Ctx) -> None:
    """The C header must not define one macro twice (word `a` bit `b_c` vs word `a_b` bit `c`)."""
    from cranecat.esi.cheader import GLOBAL_MACROS, device_macro_names

    owner: dict[str, int | None] = {name: None for name in GLOBAL_MACROS}
    for i, dev in enumerate(segment.devices):
        for macro in device_macro_names(segment, dev):
            if macro in owner:
                other = ("a built-in macro" if owner[macro] is None
                         else "this device" if owner[macro] == i else f"devices[{owner[macro]}]")
                raise ctx.child(dev_list, i).error(
                    f"generated C macro {macro} is defined twice (also by {other}); rename an entry or bit")
            owner[macro] = i
