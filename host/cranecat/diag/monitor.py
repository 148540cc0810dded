"""Diag state: everything `cranecat diag` shows, built from decoded lines.

Monitor.feed(bytes) -> lines; Monitor.snapshot() -> JSON-able dict (used by --once --json,
the recorder and the live view). Input is never trusted: values are checked against the
generated PDO layout and anything odd is counted, not raised.
"""
from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

from .parser import Counters, StreamParser
from .protocol import PROTOCOL_VERSION, Line, parse_int
from .schema import DeviceSchema, guess_device, schemas as default_schemas

# Output of the seed sketches (9600 baud, no protocol): recognised to give a precise hint.
SEED_SIGNATURES = (b"EncoderValue:", b"ServoValue:")
# Wrong-baud heuristic: this many bytes and not one valid line.
BAUD_SUSPECT_BYTES = 96


@dataclass
class Value:
    text: str
    value: int | float | None
    unit: str = ""
    plausible: bool = True
    ms: int = 0
    host_time: float = 0.0


@dataclass
class TagRate:
    times: deque = field(default_factory=lambda: deque(maxlen=64))

    def add(self, t: float) -> None:
        self.times.append(t)

    def hz(self, now: float) -> float:
        if len(self.times) < 2:
            return 0.0
        if now - self.times[-1] > 3.0:   # nothing recently: not a rate any more
            return 0.0
        span = self.times[-1] - self.times[0]
        return (len(self.times) - 1) / span if span > 0 else 0.0


class Monitor:
    def __init__(self, known: dict[str, DeviceSchema] | None = None, clock=time.monotonic,
                 max_events: int = 50):
        self.schemas = known if known is not None else default_schemas()
        self.clock = clock
        self.parser = StreamParser()
        self.counters: Counters = self.parser.counters
        self.identity: dict[str, str] = {}
        self.device: str | None = None
        self.values: dict[str, Value] = {}
        self.bits: dict[str, dict[str, int]] = {}
        self.esc: dict[str, str] = {}
        self.stats: dict[str, str] = {}
        self.events: deque[dict] = deque(maxlen=max_events)
        self.responses: deque[dict] = deque(maxlen=10)
        self.rates: dict[str, TagRate] = {}
        self.warnings: deque[str] = deque(maxlen=10)
        self.last_line_time: float | None = None
        self.last_val_ms: int | None = None
        self.seed_firmware = False
        self._tail = b""
        self._last_seq: int | None = None
        self._last_ms: int | None = None
        self.listeners: list = []          # callables(line: Line, monitor: Monitor)

    # ------------------------------------------------------------------ input
    def feed(self, data: bytes, now: float | None = None) -> list[Line]:
        now = self.clock() if now is None else now
        self._tail = (self._tail + data)[-256:]
        if not self.seed_firmware and any(s in self._tail for s in SEED_SIGNATURES):
            self.seed_firmware = True
            self.warn("seed firmware output (EncoderValue:/ServoValue: at 9600 baud, no protocol)")
        lines = self.parser.feed(data, host_time=now)
        for line in lines:
            self.consume(line)
        return lines

    def connection_reset(self) -> None:
        """Port closed / reopened: drop the partial line and the sequence expectation."""
        self.parser.reset()
        self._last_seq = None

    def warn(self, text: str) -> None:
        if not self.warnings or self.warnings[-1] != text:
            self.warnings.append(text)

    def consume(self, line: Line) -> None:
        c = self.counters
        self._track_sequence(line)
        self.last_line_time = line.host_time
        self.rates.setdefault(line.tag, TagRate()).add(line.host_time)
        handler = getattr(self, f"_on_{line.tag.lower()}", None) if line.known else None
        if handler is None:
            c.unknown_tag += 1
        else:
            handler(line)
        for listener in list(self.listeners):
            listener(line, self)

    def _track_sequence(self, line: Line) -> None:
        c = self.counters
        rebooted = self._last_ms is not None and line.ms < self._last_ms and \
            (self._last_ms - line.ms) < 0x80000000
        if rebooted:
            c.reboots += 1
            self.warn(f"slave rebooted (ms {self._last_ms} -> {line.ms})")
            self._last_seq = None
        if self._last_seq is not None:
            gap = (line.seq - self._last_seq - 1) & 0xFFFF
            if 0 < gap < 0x8000:
                c.lost += gap
        self._last_seq = line.seq
        self._last_ms = line.ms

    # ------------------------------------------------------------------ per tag
    def _on_id(self, line: Line) -> None:
        self.identity = dict(line.fields)
        dev = line.fields.get("dev")
        if dev in self.schemas:
            self.device = dev
            sch = self.schemas[dev]
            for key, want in (("vendor", sch.vendor_id), ("product", sch.product_code),
                              ("rev", sch.revision)):
                got = line.get_int(key)
                if got is not None and got != want:
                    self.warn(f"{key} 0x{got:08X} differs from the YAML 0x{want:08X}: "
                              "firmware built from another esi/slaves.yaml?")
        elif dev:
            self.warn(f"unknown device {dev!r} in ID line")
        proto = line.get_int("proto")
        if proto is not None and proto != PROTOCOL_VERSION:
            self.warn(f"slave speaks diag protocol {proto}, this host knows {PROTOCOL_VERSION}")

    def _on_val(self, line: Line) -> None:
        c = self.counters
        dev = self.device
        if dev is None or not set(line.keys) <= set(self.schemas[dev].names):
            guessed = guess_device(line.keys, self.schemas)
            if guessed is not None:
                dev = self.device = guessed
        sch = self.schemas.get(dev) if dev else None
        for key in line.keys:
            text = line.fields[key]
            spec = sch.field(key) if sch else None
            if spec is None:
                c.unknown_field += 1
                self.values[key] = Value(text, None, "", True, line.ms, line.host_time)
                continue
            try:
                value, plausible = spec.parse(text)
            except ValueError:
                value, plausible = None, False
            if not plausible:
                c.absurd += 1
            self.values[key] = Value(text, value, spec.unit, plausible, line.ms, line.host_time)
            if spec.bits and isinstance(value, int):
                self.bits[key] = {b.name: b.extract(value) for b in spec.bits}
        if sch:
            c.missing_field += sum(1 for n in sch.names if n not in line.fields)
        self.last_val_ms = line.ms

    def _on_evt(self, line: Line) -> None:
        ev = {"kind": "event", "ms": line.ms, "seq": line.seq, "host_time": line.host_time}
        ev.update(line.fields)
        self.events.append(ev)

    def _on_esc(self, line: Line) -> None:
        changed = dict(line.fields) != self.esc
        self.esc = dict(line.fields)
        if changed:
            ev = {"kind": "esc", "ms": line.ms, "seq": line.seq, "host_time": line.host_time}
            ev.update(line.fields)
            self.events.append(ev)

    def _on_sta(self, line: Line) -> None:
        for text in line.fields.values():
            try:
                v = parse_int(text)
            except ValueError:
                self.counters.absurd += 1
                continue
            if v < 0:
                self.counters.absurd += 1
        self.stats = dict(line.fields)
        dropped = line.get_int("dropped")
        if dropped is not None and dropped >= 0:
            self.counters.slave_dropped = dropped

    def _on_rsp(self, line: Line) -> None:
        r: dict[str, object] = {"ms": line.ms, "seq": line.seq, "host_time": line.host_time}
        r.update(line.fields)
        self.responses.append(r)

    # ------------------------------------------------------------------ derived
    @property
    def baud_suspect(self) -> bool:
        """Bytes are arriving but nothing decodes: probably the wrong baud rate."""
        c = self.counters
        return c.bytes >= BAUD_SUSPECT_BYTES and c.lines == 0

    def rate_hz(self, tag: str, now: float | None = None) -> float:
        r = self.rates.get(tag)
        return r.hz(self.clock() if now is None else now) if r else 0.0

    def snapshot(self, now: float | None = None) -> dict:
        now = self.clock() if now is None else now
        return {
            "device": self.device,
            "identity": dict(self.identity),
            "values": {k: v.value if v.value is not None else v.text for k, v in self.values.items()},
            "units": {k: v.unit for k, v in self.values.items() if v.unit},
            "implausible": sorted(k for k, v in self.values.items() if not v.plausible),
            "bits": {k: dict(v) for k, v in self.bits.items()},
            "esc": dict(self.esc),
            "stats": {k: _num(v) for k, v in self.stats.items()},
            "events": [dict(e) for e in self.events],
            "rates_hz": {t: round(self.rate_hz(t, now), 2) for t in sorted(self.rates)},
            "counters": self.counters.as_dict(),
            "seed_firmware": self.seed_firmware,
            "baud_suspect": self.baud_suspect,
            "warnings": list(self.warnings),
        }


def _num(text: str):
    try:
        return parse_int(text)
    except ValueError:
        return text
