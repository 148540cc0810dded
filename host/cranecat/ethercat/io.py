"""EtherCatIO: the SlaveIO protocol of cranecat.session.loop over a real (or emulated) segment.

run_loop hands PDO records (dicts) per device key; this class encodes them with the
cranecat.pdo codecs, paces the cycle, exchanges one frame, decodes the inputs and returns
None for a slave whose data the working counter does not vouch for. After a failed cycle it
lets the bus recover dropped or lost slaves, without stopping the loop.
"""
from __future__ import annotations

import contextlib
import logging
import time
from typing import Any
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

from .bus import Bus, BusConfig, RecoveryEvent, open_bus
from .cyclic import CycleStats, Ticker
from cranecat.realtime import steady_gc

log = logging.getLogger(__name__)

HEARTBEAT_FIELD = "heartbeat"
HEARTBEAT_DEVICE = "output_slave"
#: Consecutive cycles without valid output-slave data after which the outputs are forced
#: neutral (the controller may hold its last command over one missing frame).
STALE_INPUT_CYCLES = 2


@dataclass(frozen=True)
class Outage:
    """One stretch of cycles whose inputs were not all valid, and how it ended."""

    first_cycle: int
    cycles: int
    duration_s: float        # first invalid cycle -> first valid one
    after_answer_s: float    # first returned frame -> first valid cycle (the recovery time)
    wkc_errors: int
    end_s: float             # time.monotonic() of the first valid cycle


class EtherCatIO:
    """SlaveIO for run_loop: one paced bus cycle per exchange() call."""

    def __init__(self, bus: Bus, *, pace: bool = True, state_check_s: float = 0.1,
                 on_event: Callable[[RecoveryEvent], None] | None = None, box=None):
        from cranecat.pdo import bus_codec, codec

        from .segment import DEVICE_KEYS

        self.bus = bus
        self.box = box          # ControlBox: lamps out, operator input in (the crane's bus)
        self.stats = CycleStats(bus.options.period_s)
        self.events: list[tuple[int, RecoveryEvent]] = []  # (cycle, event)
        self._on_event = on_event
        self._ticker = Ticker(bus.options.period_s) if pace else None
        keys = [e.key for e in bus.expected]
        pick = {k: codec if k in DEVICE_KEYS else bus_codec for k in keys}
        self._rx = {k: pick[k](k, "rx") for k in keys if self._has(bus, k, "output_bytes")}
        self._tx = {k: pick[k](k, "tx") for k in keys if self._has(bus, k, "input_bytes")}
        self._heartbeat = 0
        from cranecat.pdo import clamp_servo_record, neutral_servo_record

        self._clamp = clamp_servo_record
        self._neutral = neutral_servo_record()
        self._invalid_streak = 0
        self.outages: list[Outage] = []
        self._outage_start: tuple[int, float, int] | None = None  # cycle, time, wkc errors
        self._answered_at: float | None = None
        self.last_frames: tuple | None = None
        # AL states are read every state_check_s even when the WKC is fine: a slave can drop
        # to SAFEOP+ERROR while its ESC still counts the LRW (as the emulator's does).
        self._check_every = max(1, round(state_check_s / bus.options.period_s))

    @staticmethod
    def _has(bus: Bus, key: str, size: str) -> bool:
        return any(getattr(e, size) > 0 for e in bus.expected if e.key == key)

    @property
    def overruns(self) -> int:
        """Cycles that started more than one period late."""
        return self._ticker.overruns if self._ticker else 0

    @property
    def period_s(self) -> float:
        return self.bus.options.period_s

    @property
    def inputs_fresh(self) -> bool:
        """False once the output slave's data were invalid long enough that the outputs go out
        neutral (another slave away does not count: the controller decides with its None)."""
        return self._invalid_streak < STALE_INPUT_CYCLES

    def _encode(self, outputs: Mapping[str, Mapping | None]) -> dict[str, bytes]:
        raw = {}
        fresh = self.inputs_fresh
        for key, c in self._rx.items():
            record = dict(outputs.get(key) or {})
            if key == HEARTBEAT_DEVICE:
                # Commands computed from stale inputs are not sent; within the YAML's limits otherwise.
                record = self._clamp(record) if fresh else {**record, **self._neutral}
                if HEARTBEAT_FIELD not in record:
                    # The output slave goes neutral when the heartbeat stalls for 100 ms, so a
                    # caller that does not count it still gets a live one.
                    self._heartbeat = (self._heartbeat + 1) & 0xFFFF
                    record[HEARTBEAT_FIELD] = self._heartbeat
            raw[key] = c.encode_fast(record)
        return raw

    def exchange(self, outputs: Mapping[str, Mapping | None], now_s: float) -> dict[str, dict | None]:
        late = self._ticker.wait() if self._ticker else 0.0
        if self.box is not None:
            outputs = {**self.box.lamp_outputs(), **outputs}
        raw = self._encode(outputs)
        result = self.bus.exchange(raw)
        replied_at = time.monotonic()   # before any recovery work of this cycle
        self.last_frames = (raw, result)     # for the recorder: the bytes on the wire
        self.stats.record(result.wkc, result.expected_wkc, result.rtt_s, late)
        periodic = self.stats.cycles % self._check_every == 0
        if not result.ok or periodic or self.bus.degraded or getattr(self.bus, "silent", False):
            for event in self.bus.maintain():
                self.events.append((self.stats.cycles, event))
                log.warning("%s", event)
                if self._on_event:
                    self._on_event(event)
        inputs = {
            key: (self._tx[key].decode_fast(data) if data is not None else None)
            for key, data in result.inputs.items() if key in self._tx
        }
        if self.box is not None:
            self.box.update(inputs)
        self._invalid_streak = 0 if inputs.get(HEARTBEAT_DEVICE) is not None else self._invalid_streak + 1
        self._track_outage(all(v is not None for v in inputs.values()), result.wkc >= 0, result.ok, replied_at)
        return inputs

    def _track_outage(self, valid: bool, answered: bool, ok: bool, replied_at: float) -> None:
        now = time.monotonic()
        if not valid:
            if self._outage_start is None:
                self._outage_start = (self.stats.cycles, now, self.stats.wkc_errors - (0 if ok else 1))
                self._answered_at = None
            if not answered:
                self._answered_at = None   # silent again: the answer that counts comes later
            elif self._answered_at is None:
                self._answered_at = replied_at
            return
        if self._outage_start is not None and not self.bus.degraded:
            cycle, start, errors = self._outage_start
            answered_at = self._answered_at if self._answered_at is not None else now
            self.outages.append(Outage(cycle, self.stats.cycles - cycle, now - start, now - answered_at,
                                       self.stats.wkc_errors - errors, now))
            self._outage_start = None

    def stop_outputs(self) -> None:
        """One last cycle with the lamps off and every valve at neutral (count 0)."""
        outputs: dict[str, Mapping] = {key: {} for key in self._rx}
        if self.box is not None:
            outputs.update(self.box.lamp_outputs(on=False))
        try:
            self.bus.exchange(self._encode(outputs))
        except Exception as exc:       # the bus may be gone: INIT and the watchdogs still apply
            log.warning("final safe cycle failed: %s", exc)


@contextlib.contextmanager
def ethercat_io(iface: str, options: BusConfig | None = None, interface: str = "pysoem",
                netns: str | None = None, segment: str | None = None, **io_kwargs) -> Iterator[EtherCatIO]:
    """Open the bus, check + map + OP, yield an EtherCatIO; a last safe cycle (lamps off,
    valves neutral), INIT and close on exit. `segment` "crane" / "bench" picks the expected
    bus (default: the bus implementation's own, the bench)."""
    from .segment import expected_segment

    kwargs: dict[str, Any] = {"netns": netns} if netns else {}
    if segment is not None:
        kwargs["expected"] = expected_segment(segment)
    bus = open_bus(interface, iface, options, **kwargs)
    bus.open()
    io = None
    try:
        bus.config()
        bus.request_op()
        with steady_gc():
            io = EtherCatIO(bus, **io_kwargs)
            yield io
    finally:
        if io is not None:
            io.stop_outputs()
        bus.close()
