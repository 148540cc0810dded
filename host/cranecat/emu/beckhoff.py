"""Device models of the crane's Beckhoff control box: the EK1818 coupler (8 DI, 4 DO, no
mailbox: its ESC runs in device emulation) and the EL3255 potentiometer terminal (mailbox
with CoE, object dictionary built from esi/segment.yaml).

Both read the operator's hands from one `BoxWorld`: the wiper counts of the five EL3255
channels, per-channel faults (underrange / overrange / error), the eight digital inputs,
set by a scenario script (`--box-script`), the control socket (`box SIGNAL VALUE`) or a
Linux joystick. The lamps the master drives come back into it (status, log line).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cranecat.esi.datatypes import BY_COE_CODE
from cranecat.esi.sii import SiiImage
from cranecat.pdo import Codec

from . import al as al_mod
from .apps import PdiPort
from .coe import OBJECT_ARRAY, ObjectDictionary, SdoServer
from .mailbox import TYPE_COE, MailboxEndpoint

# The seed's joystick calibration neutral per axis (seed-facts §2): a box at rest.
NEUTRAL_COUNTS = {"left_x": 16265, "left_y": 16369, "right_x": 16370, "right_y": 16365}
FAULTS = ("underrange", "overrange", "error")
EL3255_CHANNELS = 5
DEVICE_TYPE_AI = 0x012C1389        # 1000h: modular device profile 5001, module profile 300 (AI)


def _layout():
    from cranecat.pdo import generated_segment
    return generated_segment


@dataclass
class BoxWorld:
    """What the operator does with the box, and what the master shows on its lamps."""
    counts: list[int] = field(default_factory=lambda: [0] * EL3255_CHANNELS)
    faults: list[set] = field(default_factory=lambda: [set() for _ in range(EL3255_CHANNELS)])
    digital: list[bool] = field(default_factory=lambda: [False] * 8)     # EK1818 ch1..ch8
    lamps: dict[str, bool] = field(default_factory=dict)
    script: list[tuple[float, str, str]] = field(default_factory=list)
    joystick: Any = None            # cranecat.hid.joystick_device.JoystickDevice: sticks + buttons
    _script_pos: int = 0

    def __post_init__(self) -> None:
        for name, counts in NEUTRAL_COUNTS.items():
            self.counts[self._channel(name)] = counts

    # signal name -> where it lives (esi/segment.yaml)
    @staticmethod
    def _signal(name: str) -> dict:
        signals = _layout().SIGNALS
        if name not in signals:
            raise ValueError(f"unknown box signal {name!r} (known: {', '.join(signals)})")
        return signals[name]

    def _channel(self, name: str) -> int:
        field_name = self._signal(name)["field"]            # chN_value
        return int(field_name[2:field_name.index("_")]) - 1

    def set(self, signal: str, value: str) -> None:
        """`left_x 20000`, `left_x.error 1`, `auto_selector 1`, `ai5 12000` (EL3255 channel 5)."""
        name, _, fault = signal.partition(".")
        if name.startswith("ai") and name[2:].isdigit() and not fault:
            channel = int(name[2:])
            if not 1 <= channel <= EL3255_CHANNELS:
                raise ValueError(f"{name}: the EL3255 has channels ai1..ai{EL3255_CHANNELS}")
            self.counts[channel - 1] = int(value)
            return
        sig = self._signal(name)
        if sig["direction"] != "tx":
            raise ValueError(f"{name} is an output of the master (read it with `box`)")
        if fault:
            if fault not in FAULTS or not sig["lost_when"]:
                raise ValueError(f"{signal}: faults are {', '.join(FAULTS)} of an analog signal")
            faults = self.faults[self._channel(name)]
            (faults.add if int(value) else faults.discard)(fault)
        elif sig["lost_when"]:
            self.counts[self._channel(name)] = NEUTRAL_COUNTS[name] if value == "neutral" else int(value)
        else:
            self.digital[int(sig["field"][2:]) - 1] = bool(int(value))

    def load_script(self, path: Path) -> None:
        """Lines `T_S SIGNAL VALUE` (seconds of firmware time); `#` starts a comment."""
        steps = []
        scratch = BoxWorld()                    # every step is tried once now, not mid-run
        for n, line in enumerate(path.read_text().splitlines(), 1):
            words = line.split("#", 1)[0].split()
            if not words:
                continue
            try:
                if len(words) != 3:
                    raise ValueError(f"expected `T_S SIGNAL VALUE`, got {line.strip()!r}")
                scratch.set(words[1], words[2])
                steps.append((float(words[0]), words[1], words[2]))
            except ValueError as exc:
                raise ValueError(f"{path}:{n}: {exc}") from None
        self.script = sorted(steps, key=lambda s: s[0])
        self._script_pos = 0

    def open_joystick(self, path: str) -> None:
        """A Linux joystick moves the sticks (axes 0..3) and presses the four buttons (0..3:
        left, left-front, right, right-front); the selectors stay with script and socket."""
        from cranecat.control import ControlConfig
        from cranecat.control.joystick import OperatorInput
        from cranecat.hid.joystick_device import JoystickDevice
        self.joystick = JoystickDevice(path, ControlConfig.load(None, "cranecat").joystick, OperatorInput())

    def advance(self, now_s: float) -> None:
        while self._script_pos < len(self.script) and self.script[self._script_pos][0] <= now_s:
            _t, signal, value = self.script[self._script_pos]
            self.set(signal, value)
            self._script_pos += 1
        if self.joystick is not None:
            op = self.joystick.poll()
            for axis, counts in zip(NEUTRAL_COUNTS, op.joystick_raw):
                self.counts[self._channel(axis)] = counts
            for button in ("button_left", "button_left_front", "button_right", "button_right_front"):
                self.digital[int(self._signal(button)["field"][2:]) - 1] = getattr(op, button)

    def summary(self) -> str:
        faults = ",".join(f"ch{n + 1}:{'+'.join(sorted(f))}" for n, f in enumerate(self.faults) if f) or "-"
        lamps = " ".join(f"{k}={int(v)}" for k, v in sorted(self.lamps.items())) or "lamps=-"
        return (f"counts={','.join(str(c) for c in self.counts)} faults={faults}"
                f" di={''.join(str(int(d)) for d in self.digital)} {lamps}")


class Ek1818App:
    """The coupler's own I/O: inputs straight into its SM, outputs to the lamps. Without a
    running output SM (not OP, watchdog expired) the ESC switches the outputs off."""

    def __init__(self, key: str, world: BoxWorld):
        self.world = world
        dev = _layout().DEVICES[key]
        self.tx = Codec(key, "tx", dev["pdos"]["tx"])
        self.rx = Codec(key, "rx", dev["pdos"]["rx"])
        self.lamp_fields = {sig: spec["field"] for sig, spec in _layout().SIGNALS.items()
                            if spec["position"] == key and spec["direction"] == "rx"}
        self.outputs: dict = {}

    def step(self, pdi: PdiPort, now_s: float) -> None:
        self.world.advance(now_s)
        pdi.write_inputs(self.tx.encode_fast({f"ch{n + 1}": v for n, v in enumerate(self.world.digital)}))
        raw = pdi.read_outputs()
        live = len(raw or b"") == self.rx.size and pdi.operational and pdi.watchdog_ok
        self.outputs = self.rx.decode_fast(raw) if raw is not None and live else {}
        lamps = {sig: bool(self.outputs.get(name, False)) for sig, name in self.lamp_fields.items()}
        if lamps != self.world.lamps:
            print("cranecat-emu: box lamps " + " ".join(f"{k}={int(v)}" for k, v in sorted(lamps.items())),
                  file=sys.stderr, flush=True)
            self.world.lamps = lamps

    def summary(self) -> str:
        return "app=ek1818 " + self.world.summary()


class El3255App:
    """Five wiper inputs sampled every step; the TxPDO toggle flips with every sample. The
    mailbox is served from PREOP on; the object dictionary comes from the segment layout."""

    def __init__(self, key: str, world: BoxWorld, sii: SiiImage):
        self.world = world
        self.key = key
        dev = _layout().DEVICES[key]
        self.tx = Codec(key, "tx", dev["pdos"]["tx"])
        self._pdi: PdiPort | None = None
        self.od = build_el3255_od(dev, sii)
        # field name -> its channel object entry, refreshed with every sample
        self._od_fields = {e.name: self.od.entry(e.index, e.subindex)
                           for p in sii.txpdo for e in p.entries if e.index}
        self.sdo = SdoServer(self.od, state=lambda: self._pdi.al_state if self._pdi else al_mod.PREOP)
        self.mailbox = MailboxEndpoint({TYPE_COE: self.sdo})
        self._toggle = False
        self._state = al_mod.INIT

    def step(self, pdi: PdiPort, now_s: float) -> None:
        self._pdi = pdi
        self.world.advance(now_s)
        state = pdi.al_state
        if state == al_mod.INIT and self._state != al_mod.INIT:
            self.mailbox.reset()
        self._state = state
        if state != al_mod.INIT:
            self.mailbox.service(pdi)
        self._toggle = not self._toggle
        record = {}
        for n in range(EL3255_CHANNELS):
            record.update(self._channel(n))
        pdi.write_inputs(self.tx.encode_fast(record))

    def _channel(self, n: int) -> dict:
        counts = max(-32768, min(32767, self.world.counts[n]))
        faults = self.world.faults[n]
        under, over = "underrange" in faults, "overrange" in faults
        error = under or over or "error" in faults
        values = {"underrange": under, "overrange": over, "error": error, "sync_error": False,
                  "txpdo_state": error, "txpdo_toggle": self._toggle, "value": counts,
                  "limit1": self._limit(n, 1, counts), "limit2": self._limit(n, 2, counts)}
        record = {f"ch{n + 1}_{name}": value for name, value in values.items()}
        for name, value in record.items():
            entry = self._od_fields.get(name)
            if entry is not None:
                entry.set_int(int(value))
        return record

    def _limit(self, n: int, which: int, counts: int) -> int:
        """0x80n0:07/08 enable, :13/:14 limit: 1 below, 2 above, 3 equal (0 = off)."""
        settings = 0x8000 + 0x10 * n
        if not self.od.entry(settings, 6 + which).as_int():
            return 0
        limit = self.od.entry(settings, 0x12 + which).as_int()
        return 1 if counts < limit else 2 if counts > limit else 3

    def summary(self) -> str:
        return (f"app=el3255 {self.sdo.counters.summary()} mbx_repeated={self.mailbox.counters.repeated} "
                + self.world.summary())


def build_el3255_od(dev: dict, sii: SiiImage) -> ObjectDictionary:
    """The terminal's object dictionary: identity, SM types and PDO assignment; the PDO
    mapping objects and the channel objects 0x60n0 as the SII (generated from
    esi/segment.yaml) maps them; the channel settings 0x80n0."""
    od = ObjectDictionary()
    od.var(0x1000, "Device type", "UDINT", DEVICE_TYPE_AI)
    od.var(0x1008, "Device name", "VISIBLE_STRING", dev["name"])
    od.var(0x1009, "Hardware version", "VISIBLE_STRING", "00")
    od.var(0x100A, "Software version", "VISIBLE_STRING", "01")
    od.record(0x1018, "Identity", [(1, "Vendor ID", "UDINT", dev["vendor_id"], "ro"),
                                   (2, "Product code", "UDINT", dev["product_code"], "ro"),
                                   (3, "Revision", "UDINT", dev["revision"], "ro"),
                                   (4, "Serial number", "UDINT", 0, "ro")])
    od.record(0x1C00, "Sync manager type", [(n + 1, f"SubIndex {n + 1:03d}", "USINT", sm.type, "ro")
                                            for n, sm in enumerate(sii.syncm)], code=OBJECT_ARRAY)
    for sm_index, assign in ((2, 0x1C12), (3, 0x1C13)):
        pdos = [p for p in sii.rxpdo + sii.txpdo if p.sm == sm_index]
        od.record(assign, "RxPDO assign" if sm_index == 2 else "TxPDO assign",
                  [(i + 1, f"SubIndex {i + 1:03d}", "UINT", p.index, "ro") for i, p in enumerate(pdos)],
                  code=OBJECT_ARRAY)
    channels: dict[int, list] = {}
    for pdo in sii.txpdo + sii.rxpdo:
        od.record(pdo.index, pdo.name, [(s + 1, f"SubIndex {s + 1:03d}", "UDINT",
                                         e.index << 16 | e.subindex << 8 | e.bit_len, "ro")
                                        for s, e in enumerate(pdo.entries)])
        for e in pdo.entries:
            if e.index:
                channels.setdefault(e.index, []).append(
                    (e.subindex, e.name, BY_COE_CODE[e.data_type].name, 0, "ro"))
    for n, (index, entries) in enumerate(sorted(channels.items())):
        od.record(index, f"AI Inputs Ch.{n + 1}", entries)
        od.record(0x8000 + (index - 0x6000), f"AI Settings Ch.{n + 1}", [
            (6, "Enable filter", "BOOL", 1, "rw"), (7, "Enable limit 1", "BOOL", 0, "rw"),
            (8, "Enable limit 2", "BOOL", 0, "rw"), (0x13, "Limit 1", "INT", 0, "rw"),
            (0x14, "Limit 2", "INT", 0, "rw"),
            (0x15, "Filter settings", "UINT", 0, "rw_preop")])
    return od


def build_box_applications(keys: list[str], world: BoxWorld, siis: dict[str, SiiImage]) -> dict:
    """Applications of the Beckhoff positions among `keys`, by device name in the layout."""
    apps: dict[str, Any] = {}
    for key in keys:
        name = _layout().DEVICES[key]["name"]
        if name == "EL3255":
            apps[key] = El3255App(key, world, siis[key])
        elif name == "EK1818":
            apps[key] = Ek1818App(key, world)
        else:
            raise ValueError(f"no device model for {name} ({key})")
    return apps
