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
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

from .bus import Bus, BusConfig, RecoveryEvent, open_bus
from .cyclic import CycleStats, Ticker
from cranecat.realtime import steady_gc

log = logging.getLogger(__name__)

HEARTBEAT_FIELD = "heartbeat"
HEARTBEAT_DEVICE = "output_slave"
#: Consecutive cycles without valid inputs after which the outputs are forced neutral (the
#: controller may hold its last command over one missing frame; a known-down slave or a
#: silent segment forces neutral at once).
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
                 on_event: Callable[[RecoveryEvent], None] | None = None):
        from cranecat.pdo import codec

        self.bus = bus
        self.stats = CycleStats(bus.options.period_s)
        self.events: list[tuple[int, RecoveryEvent]] = []  # (cycle, event)
        self._on_event = on_event
        self._ticker = Ticker(bus.options.period_s) if pace else None
        keys = [e.key for e in bus.expected]
        self._rx = {k: codec(k, "rx") for k in keys}
        self._tx = {k: codec(k, "tx") for k in keys}
        self._heartbeat = 0
        from cranecat.pdo import clamp_servo_record, neutral_servo_record

        self._clamp = clamp_servo_record
        self._neutral = neutral_servo_record()
        self._invalid_streak = 0
        self.outages: list[Outage] = []
        self._outage_start: tuple[int, float, int] | None = None  # cycle, time, wkc errors
        self._answered_at: float | None = None
        # AL states are read every state_check_s even when the WKC is fine: a slave can drop
        # to SAFEOP+ERROR while its ESC still counts the LRW (as the emulator's does).
        self._check_every = max(1, round(state_check_s / bus.options.period_s))

    @property
    def overruns(self) -> int:
        """Cycles that started more than one period late."""
        return self._ticker.overruns if self._ticker else 0

    @property
    def period_s(self) -> float:
        return self.bus.options.period_s

    @property
    def inputs_fresh(self) -> bool:
        """False once the inputs were invalid long enough (or a slave is known down) that the
        outputs go out neutral."""
        return self._invalid_streak < STALE_INPUT_CYCLES and not self.bus.degraded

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
        result = self.bus.exchange(self._encode(outputs))
        replied_at = time.monotonic()   # before any recovery work of this cycle
        self.stats.record(result.wkc, result.expected_wkc, result.rtt_s, late)
        periodic = self.stats.cycles % self._check_every == 0
        if not result.ok or periodic or self.bus.degraded or getattr(self.bus, "silent", False):
            for event in self.bus.maintain():
                self.events.append((self.stats.cycles, event))
                log.warning("%s", event)
                if self._on_event:
                    self._on_event(event)
        decoded = {
            key: (self._tx[key].decode_fast(data) if data is not None else None)
            for key, data in result.inputs.items()
        }
        self._track_outage(all(v is not None for v in decoded.values()), result.wkc >= 0, result.ok, replied_at)
        return decoded

    def _track_outage(self, valid: bool, answered: bool, ok: bool, replied_at: float) -> None:
        now = time.monotonic()
        if not valid:
            self._invalid_streak += 1
            if self._outage_start is None:
                self._outage_start = (self.stats.cycles, now, self.stats.wkc_errors - (0 if ok else 1))
                self._answered_at = None
            if not answered:
                self._answered_at = None   # silent again: the answer that counts comes later
            elif self._answered_at is None:
                self._answered_at = replied_at
            return
        self._invalid_streak = 0
        if self._outage_start is not None and not self.bus.degraded:
            cycle, start, errors = self._outage_start
            answered_at = self._answered_at if self._answered_at is not None else now
            self.outages.append(Outage(cycle, self.stats.cycles - cycle, now - start, now - answered_at,
                                       self.stats.wkc_errors - errors, now))
            self._outage_start = None


@contextlib.contextmanager
def ethercat_io(iface: str, options: BusConfig | None = None, interface: str = "pysoem",
                netns: str | None = None, **io_kwargs) -> Iterator[EtherCatIO]:
    """Open the bus, check + map + OP, yield an EtherCatIO; INIT and close on exit."""
    bus = open_bus(interface, iface, options, **({"netns": netns} if netns else {}))
    bus.open()
    try:
        bus.config()
        bus.request_op()
        with steady_gc():
            yield EtherCatIO(bus, **io_kwargs)
    finally:
        bus.close()
