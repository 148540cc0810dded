"""Load and validate esi/segment.yaml: the crane's whole bus, position by position.

Our two devices come from esi/slaves.yaml (already validated into a model.Segment); the
third-party devices (Beckhoff control box) are described in segment.yaml with the same PDO
schema, several PDOs per direction and a mailbox. Every problem raises SpecError with
`file:line: path: message`.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cranecat.esi import spec
from cranecat.esi.model import COE_DETAILS, MAILBOX_PROTOCOLS, Device, Mailbox, Pdo, Segment
from cranecat.esi.yamlsrc import SpecError, YMap, YSeq, load_yaml

# What `cranecat run` reads from the control box (seed-facts §2); direction = master's
# source: "tx" signals are inputs, "rx" signals outputs.
ANALOG_SIGNALS = ("left_x", "left_y", "right_x", "right_y")
DIGITAL_INPUT_SIGNALS = ("auto_selector", "manual_selector", "button_right_front",
                         "button_left_front", "button_left", "button_right")
OUTPUT_SIGNALS = ("lamp_green", "lamp_red")
REQUIRED_SIGNALS = {**{s: "tx" for s in ANALOG_SIGNALS + DIGITAL_INPUT_SIGNALS},
                    **{s: "rx" for s in OUTPUT_SIGNALS}}
THIRD_PARTY_EEPROM_BYTES = 2048


@dataclass(frozen=True)
class Signal:
    name: str
    position: str               # position key
    direction: str              # "tx" (input) or "rx" (output)
    field: str                  # word or bit name in that direction's image
    lost_when: tuple[str, ...] = ()


@dataclass(frozen=True)
class BusPosition:
    key: str
    device: Device              # position and vendor filled in
    vendor_name: str
    ours: bool                  # a device of esi/slaves.yaml
    signals: tuple[Signal, ...] = ()

    @property
    def vendor_id(self) -> int:
        assert self.device.vendor_id is not None
        return self.device.vendor_id


@dataclass(frozen=True)
class ThirdParty:
    """A third-party device and the one-device Segment its SII image is encoded with."""
    name: str
    device: Device
    segment: Segment


@dataclass(frozen=True)
class BusSpec:
    source: str
    positions: tuple[BusPosition, ...]
    bench: tuple[str, ...]
    third_party: tuple[ThirdParty, ...]

    def position(self, key: str) -> BusPosition:
        for pos in self.positions:
            if pos.key == key:
                return pos
        raise KeyError(key)

    @property
    def signals(self) -> tuple[Signal, ...]:
        return tuple(s for p in self.positions for s in p.signals)


def load_bus(path: str | Path, ours: Segment) -> BusSpec:
    """Parse and validate `path` against our devices; raises SpecError on any problem."""
    path = Path(path)
    data = load_yaml(path)
    ctx = spec._Ctx(str(path), "", getattr(data, "line", 1))
    root = spec._mapping(data, ctx, {"positions", "bench", "third_party"}, {"positions", "bench"})
    tp_ctx = ctx.child(root, "third_party")
    third_party: dict[str, ThirdParty] = {}
    if "third_party" in root:
        items = spec._sequence(root["third_party"], tp_ctx)
        for i, item in enumerate(items):
            c = tp_ctx.child(items, i)
            tp = _third_party(item, c)
            if tp.name in third_party:
                raise c.error(f"duplicate third-party device {tp.name!r}")
            third_party[tp.name] = tp
    pos_ctx = ctx.child(root, "positions")
    items = spec._sequence(root["positions"], pos_ctx)
    positions: list[BusPosition] = []
    for i, item in enumerate(items):
        positions.append(_position(item, pos_ctx.child(items, i), i, ours, third_party))
    _check_positions(positions, items, pos_ctx, ours)
    bench = _bench(root, ctx, ours)
    return BusSpec(str(path), tuple(positions), bench, tuple(third_party.values()))


def _third_party(value: Any, ctx: spec._Ctx) -> ThirdParty:
    m = spec._mapping(value, ctx,
                      {"name", "description", "vendor", "group", "product_code", "revision", "eeprom_bytes",
                       "config_data", "sync_managers", "mailbox", "txpdos", "rxpdos", "physics"},
                      {"name", "vendor", "group", "product_code", "revision", "sync_managers"})
    name = spec._str(m, "name", ctx, pattern=spec.FILE_SAFE, what="a plain name ([A-Za-z0-9_.-]+)")
    vctx = ctx.child(m, "vendor")
    vendor = spec._mapping(m["vendor"], vctx, {"id", "name"}, {"id", "name"})
    gctx = ctx.child(m, "group")
    group = spec._mapping(m["group"], gctx, {"type", "name"}, {"type", "name"})
    lists: dict[str, list[Pdo]] = {}
    names: dict[str, str] = {}
    for yaml_key, direction in (("txpdos", "tx"), ("rxpdos", "rx")):
        if yaml_key not in m:
            continue
        lc = ctx.child(m, yaml_key)
        items = spec._sequence(m[yaml_key], lc)
        lists[direction] = []
        for i, item in enumerate(items):
            pc = lc.child(items, i)
            pdo = spec._pdo(item, pc, direction)
            for entry in pdo.entries:
                for field_name in (entry.name, *(b.name for b in entry.bits)):
                    if field_name in names:
                        raise pc.error(f"field {field_name!r} also in {names[field_name]}")
                    names[field_name] = pc.path
            if lists[direction] and pdo.sm != lists[direction][0].sm:
                raise pc.child(item, "sm").error("all PDOs of one direction must be assigned to one sync manager")
            lists[direction].append(pdo)
    if not lists:
        raise ctx.error("a device needs txpdos or rxpdos")
    combined = {d: _combine(pdos) for d, pdos in lists.items()}
    smc = ctx.child(m, "sync_managers")
    sms = spec._sync_managers(spec._sequence(m["sync_managers"], smc), smc, combined)
    mailbox = _mailbox(m, ctx, sms)
    eeprom_bytes = spec._int(m, "eeprom_bytes", ctx, 256, 65536, THIRD_PARTY_EEPROM_BYTES)
    device = Device(
        key=name.lower().replace("-", "_").replace(".", "_"), name=name,
        description=spec._str(m, "description", ctx, ""),
        product_code=spec._int(m, "product_code", ctx, 0, 0xFFFFFFFF),
        revision=spec._int(m, "revision", ctx, 0, 0xFFFFFFFF),
        config_data=spec._config_data(m, ctx), sync_managers=sms,
        fmmu=tuple(sm.esi_text for sm in sms if sm.kind in ("outputs", "inputs") and sm.length),
        pdos=combined, dc=(), position=0, physics=spec._str(m, "physics", ctx, "YY"),
        vendor_id=spec._int(vendor, "id", vctx, 0, 0xFFFFFFFF), mailbox=mailbox,
        pdo_list=tuple(lists.get("tx", []) + lists.get("rx", [])))
    segment = Segment(source=ctx.file, vendor_id=device.vendor_id or 0,
                      vendor_name=spec._str(vendor, "name", vctx),
                      group_type=spec._sii_text(group, "type", gctx), group_name=spec._sii_text(group, "name", gctx),
                      eeprom_bytes=eeprom_bytes, devices=(device,))
    return ThirdParty(name, device, segment)


def _combine(pdos: list[Pdo]) -> Pdo:
    """The process image of one direction: the assigned PDOs back to back."""
    entries, offset = [], 0
    for pdo in pdos:
        for entry in pdo.entries:
            entries.append(dataclasses.replace(entry, offset=offset))
            offset += entry.size
    first = pdos[0]
    return dataclasses.replace(first, entries=tuple(entries))


def _mailbox(m: YMap, ctx: spec._Ctx, sms) -> Mailbox | None:
    boxes = {sm.kind: sm for sm in sms if sm.kind in ("mbox_out", "mbox_in")}
    if "mailbox" not in m:
        if boxes:
            raise ctx.error("mailbox sync managers need a `mailbox:` entry (protocols)")
        return None
    c = ctx.child(m, "mailbox")
    mb = spec._mapping(m["mailbox"], c, {"protocols", "coe"}, {"protocols"})
    if set(boxes) != {"mbox_out", "mbox_in"}:
        raise c.error("a mailbox needs one mbox_out and one mbox_in sync manager")
    protocols = 0
    pc = c.child(mb, "protocols")
    for i, word in enumerate(spec._sequence(mb["protocols"], pc)):
        if word not in MAILBOX_PROTOCOLS:
            known = ", ".join(MAILBOX_PROTOCOLS)
            raise pc.child(mb["protocols"], i).error(f"unknown protocol {word!r} (known: {known})")
        protocols |= MAILBOX_PROTOCOLS[word]
    details = 0
    if "coe" in mb:
        cc = c.child(mb, "coe")
        for i, word in enumerate(spec._sequence(mb["coe"], cc)):
            if word not in COE_DETAILS:
                raise cc.child(mb["coe"], i).error(f"unknown CoE detail {word!r} (known: {', '.join(COE_DETAILS)})")
            details |= COE_DETAILS[word]
        if not protocols & MAILBOX_PROTOCOLS["CoE"]:
            raise cc.error("CoE details without the CoE protocol")
    out, inn = boxes["mbox_out"], boxes["mbox_in"]
    for sm in (out, inn):
        if sm.length < 16:
            raise ctx.child(m, "sync_managers").error(f"mailbox sync manager {sm.index} needs a length (>= 16 bytes)")
    return Mailbox(out.start, out.length, inn.start, inn.length, protocols, details)


def _position(value: Any, ctx: spec._Ctx, index: int, ours: Segment,
              third_party: dict[str, ThirdParty]) -> BusPosition:
    m = spec._mapping(value, ctx, {"key", "device", "signals"}, {"key"})
    key = spec._identifier(m, "key", ctx)
    if "device" in m:
        name = spec._str(m, "device", ctx)
        if name not in third_party:
            known = ", ".join(third_party) or "none"
            raise ctx.child(m, "device").error(f"unknown third-party device {name!r} (third_party: {known})")
        tp = third_party[name]
        device = dataclasses.replace(tp.device, key=key, position=index)
        pos = BusPosition(key, device, tp.segment.vendor_name, ours=False)
    else:
        try:
            device = ours.device(key)
        except KeyError:
            known = ", ".join(d.key for d in ours.devices)
            raise ctx.child(m, "key").error(
                f"{key!r} is not a device of esi/slaves.yaml ({known}); a third-party device needs `device:`") from None
        device = dataclasses.replace(device, position=index, vendor_id=ours.vendor_id)
        pos = BusPosition(key, device, ours.vendor_name, ours=True)
    if "signals" in m:
        pos = dataclasses.replace(pos, signals=_signals(m["signals"], ctx.child(m, "signals"), pos))
    return pos


def _fields(device: Device, direction: str) -> dict[str, bool]:
    """Field name -> whether it is a bit field, of one direction's image."""
    pdo = device.pdo(direction)
    out: dict[str, bool] = {}
    for entry in pdo.entries if pdo is not None else ():
        out[entry.name] = False
        out.update({b.name: True for b in entry.bits})
    return out


def _signals(value: Any, ctx: spec._Ctx, pos: BusPosition) -> tuple[Signal, ...]:
    m = spec._mapping(value, ctx, set(REQUIRED_SIGNALS))
    signals = []
    for name, item in m.items():
        c = ctx.child(m, name)
        sm = spec._mapping(item, c, {"field", "lost_when"}, {"field"})
        field = spec._str(sm, "field", c)
        direction = REQUIRED_SIGNALS[name]
        fields = _fields(pos.device, direction)
        if field not in fields:
            image = "inputs (TxPDO)" if direction == "tx" else "outputs (RxPDO)"
            raise c.child(sm, "field").error(f"{field!r} is not a field of {pos.device.name}'s {image}")
        if name not in ANALOG_SIGNALS and not fields[field]:
            raise c.child(sm, "field").error(f"{name} is a switch: {field!r} must be a bit field")
        lost: list[str] = []
        if "lost_when" in sm:
            lc = c.child(sm, "lost_when")
            for i, bit in enumerate(spec._sequence(sm["lost_when"], lc)):
                if not isinstance(bit, str) or not _fields(pos.device, "tx").get(bit):
                    raise lc.child(sm["lost_when"], i).error(
                        f"{bit!r} is not a bit field of {pos.device.name}'s inputs")
                lost.append(bit)
        signals.append(Signal(name, pos.key, direction, field, tuple(lost)))
    return tuple(signals)


def _check_positions(positions: list[BusPosition], items: YSeq, ctx: spec._Ctx, ours: Segment) -> None:
    seen: dict[str, int] = {}
    for i, pos in enumerate(positions):
        if pos.key in seen:
            raise ctx.child(items, i).error(f"duplicate position key {pos.key!r} (also positions[{seen[pos.key]}])")
        seen[pos.key] = i
    missing = [d.key for d in ours.devices if d.key not in seen]
    if missing:
        raise ctx.error(f"esi/slaves.yaml device(s) {', '.join(missing)} missing from the bus")
    where: dict[str, str] = {}
    for i, pos in enumerate(positions):
        for sig in pos.signals:
            if sig.name in where:
                raise ctx.child(items, i).error(f"signal {sig.name!r} also mapped at {where[sig.name]}")
            where[sig.name] = pos.key
    absent = [name for name in REQUIRED_SIGNALS if name not in where]
    if absent:
        raise ctx.error(f"control-box signal(s) not mapped to any position: {', '.join(absent)}")


def _bench(root: YMap, ctx: spec._Ctx, ours: Segment) -> tuple[str, ...]:
    c = ctx.child(root, "bench")
    items = spec._sequence(root["bench"], c)
    keys = {d.key for d in ours.devices}
    out: list[str] = []
    for i, key in enumerate(items):
        if key not in keys or key in out:
            raise c.child(items, i).error(f"{key!r}: bench positions are distinct devices of esi/slaves.yaml")
        out.append(key)
    return tuple(out)


__all__ = ["BusPosition", "BusSpec", "Signal", "SpecError", "ThirdParty", "load_bus", "REQUIRED_SIGNALS",
           "ANALOG_SIGNALS", "DIGITAL_INPUT_SIGNALS", "OUTPUT_SIGNALS"]
