"""The control loop's one hook: what the recorder and the HMI see of each cycle.

run_loop calls, on one object:

    hooks.start(io, controller, scenario, dt)     once, before the first cycle
    op = hooks.operator(op, now_s)                every cycle: HMI switches drained here
    hooks.on_cycle(k, now_s, outputs, inputs, op, out)   every cycle, after the controller

LoopHooks turns those calls into one `Cycle` (with the bus facts of that cycle: raw frames,
round trip, working-counter errors, recovery events) and hands it to its observers. Work
in the loop thread stays small: references and counters, no formatting, no I/O; the
observers move the cycle to their own thread.
"""
from __future__ import annotations

import os
import time
from array import array
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

PERIOD_WINDOW = 1000        # cycle periods kept for the live statistics (10 s at 10 ms)


@dataclass(slots=True)
class Cycle:
    k: int
    t: float                        # loop time (scenario clock), s
    wall_ns: int                    # time.time_ns() when the cycle was handed over
    period_s: float                 # perf_counter distance to the previous cycle (nan for the first)
    outputs: dict
    inputs: dict
    op: Any                         # OperatorInput actually used
    out: Any                        # ControlOutput
    hmi: dict                       # HMI switch overrides in force ({name: bool | None})
    frames: tuple | None = None     # (raw out {key: bytes}, raw in {key: bytes | None}, wkc, expected)
    rtt_s: float | None = None
    events: list = field(default_factory=list)   # (kind, slave, detail) new this cycle
    path_finished: bool = False
    truth: dict | None = None


class Observer:
    """What LoopHooks hands cycles to. Every method runs in the loop thread: keep them short."""

    def begin(self, hooks: "LoopHooks") -> None: ...

    def cycle(self, cycle: Cycle) -> None: ...

    def end(self, reason: str) -> None: ...

    def helper_threads(self) -> list[int]:
        """Native ids of the threads this observer runs (given the loop's FIFO priority - 1)."""
        return []


class LoopHooks:
    """The hook object run_loop calls; fans the cycle out to the observers (recorder, HMI)."""

    def __init__(self, observers: Sequence[Observer] | None = None, commands=None):
        self.observers = list(observers or [])
        self.commands = commands            # cranecat.hmi.commands.SwitchBoard or None
        self.io = None
        self.controller = None
        self.scenario = None
        self.dt = 0.0
        self.transport = "simulation"
        self.periods = array("d", [0.0] * PERIOD_WINDOW)
        self.period_count = 0
        self.counters = {"cycles": 0, "wkc_errors": 0, "lost_frames": 0, "late_frames": 0,
                         "overruns": 0, "recoveries": 0}
        self.slave_data: dict[str, bool] = {}     # key -> valid inputs this cycle
        self.slave_state: dict[Any, str] = {}     # key -> last known state text
        self.last_events: list = []         # (k, t, kind, slave, detail), newest last, bounded
        self.stopped: str | None = None
        self._prev_perf: float | None = None
        self._prev_out: Any = None
        self._key_at: dict = {}
        self._event_seen = 0

    # -- run_loop's interface --------------------------------------------------------------
    def start(self, io, controller, scenario, dt: float) -> None:
        self.io, self.controller, self.scenario, self.dt = io, controller, scenario, dt
        self.transport = "ethercat" if hasattr(io, "bus") else "simulation"
        names = self.slave_names()
        bus = getattr(io, "bus", None)
        self._key_at = {e.position: e.key for e in bus.expected} if bus is not None else {}
        self.slave_state = {name: "OP" if self.transport == "ethercat" else "simulated" for name in names}
        for obs in self.observers:
            obs.begin(self)
        _helpers_below_the_loop(self.observers)

    def operator(self, op, now_s: float):
        if self.commands is None:
            return op
        return self.commands.apply(op)

    def on_cycle(self, k: int, now_s: float, outputs: dict, inputs: dict, op, out) -> None:
        perf = time.perf_counter()
        period = perf - self._prev_perf if self._prev_perf is not None else float("nan")
        self._prev_perf = perf
        if period == period:
            self.periods[self.period_count % PERIOD_WINDOW] = period
            self.period_count += 1
        c = self.counters
        c["cycles"] += 1
        io = self.io
        cycle = Cycle(k, now_s, time.time_ns(), period, outputs, inputs, op, out,
                      self.commands.overrides() if self.commands is not None else {})
        events = cycle.events
        if self.commands is not None:
            for text in self.commands.take_applied():
                events.append(("hmi-command", None, text))
        frames = getattr(io, "last_frames", None)
        if frames is not None:
            raw_out, result = frames
            cycle.frames = (raw_out, result.inputs, result.wkc, result.expected_wkc)
            cycle.rtt_s = result.rtt_s
            if result.wkc < 0:
                c["lost_frames"] += 1
                events.append(("lost-frame", None, f"no frame back within {result.rtt_s * 1e3:.1f} ms"))
            elif result.wkc != result.expected_wkc:
                events.append(("wkc-error", None, f"wkc {result.wkc}, expected {result.expected_wkc}"))
            elif period == period and result.rtt_s > self.dt > 0:
                c["late_frames"] += 1
                events.append(("late-frame", None, f"round trip {result.rtt_s * 1e3:.1f} ms"))
            if result.wkc != result.expected_wkc:
                c["wkc_errors"] += 1
            bus_events = getattr(io, "events", ())
            while self._event_seen < len(bus_events):
                _, event = bus_events[self._event_seen]
                self._event_seen += 1
                c["recoveries"] += 1
                name = self._key_at.get(getattr(event, "position", None), getattr(event, "name", None))
                what = getattr(event, "what", "")
                self.slave_state[name] = _state_after(what, getattr(event, "detail", ""), self.slave_state.get(name))
                events.append(("recovery", name, str(event)))
        c["overruns"] = getattr(io, "overruns", 0)
        for key, record in inputs.items():
            valid = record is not None
            if self.slave_data.get(key, True) != valid:
                events.append(("slave-answers" if valid else "slave-silent", key,
                               "valid inputs again" if valid else "no valid inputs"))
            self.slave_data[key] = valid
        prev = self._prev_out
        if prev is not None:
            if out.mode != prev.mode:
                events.append(("mode", None, f"{prev.mode} -> {out.mode}"))
            if out.sensors_ok != prev.sensors_ok:
                events.append(("sensors-ok" if out.sensors_ok else "sensors-lost", None,
                               "sensors healthy again" if out.sensors_ok else "SENSORS LOST"))
            if out.ik_ok != prev.ik_ok:
                events.append(("ik", None, "solution found" if out.ik_ok else "no IK solution"))
        self._prev_out = out
        path = getattr(self.controller, "path", None)
        cycle.path_finished = bool(getattr(path, "finished", False))
        truth = getattr(io, "truth", None)
        if truth is not None:
            cycle.truth = truth()
        if events:
            for kind, slave, detail in events:
                self.note(k, now_s, kind, slave, detail)
        for obs in self.observers:
            obs.cycle(cycle)

    # -- the owner's side ------------------------------------------------------------------
    def stop(self, reason: str) -> None:
        """The loop ended (finished, interrupted, fault: ...); observers finish their files."""
        if self.stopped is not None:
            return
        self.stopped = reason
        for obs in self.observers:
            obs.end(reason)

    def note(self, k: int, t: float, kind: str, slave, detail: str) -> None:
        self.last_events.append((k, t, kind, slave, detail))
        if len(self.last_events) > 200:
            del self.last_events[:100]

    def slave_names(self) -> list[str]:
        io = self.io
        bus = getattr(io, "bus", None)
        if bus is not None:
            return [e.key for e in bus.expected]
        return ["output_slave", "input_slave"]

    def period_stats_us(self) -> dict:
        """Percentiles of the last PERIOD_WINDOW cycle periods (read from any thread)."""
        from cranecat.ethercat.cyclic import percentile

        n = min(self.period_count, PERIOD_WINDOW)
        values = sorted(self.periods[:n]) if n else []
        if not values:
            return {"n": 0}
        us = [v * 1e6 for v in values]
        return {"n": n, "min": us[0], "p50": percentile(us, 50), "p99": percentile(us, 99), "max": us[-1]}


def _helpers_below_the_loop(observers) -> None:
    """A loop thread at SCHED_FIFO gets its helper threads (writer, web server) one below it.

    They hold the GIL the loop needs: at normal priority a busy machine (a browser showing
    the page, other work) could preempt them while they hold it and the loop would wait.
    """
    try:
        if os.sched_getscheduler(0) != os.SCHED_FIFO:
            return
        priority = max(1, os.sched_getparam(0).sched_priority - 1)
        for obs in observers:
            for tid in getattr(obs, "helper_threads", lambda: [])():
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError):
        pass        # not permitted or not Linux: normal scheduling


def _state_after(what: str, detail: str, previous: str | None) -> str:
    """AL state as the recovery events tell it (the supervisor reads states every 100 ms)."""
    if what in ("op", "recovered"):
        return "OP" if what == "op" else "answers, not OP yet"
    if what == "lost":
        return "LOST (no answer)"
    if what == "dropped" and detail.startswith("state "):
        return detail[len("state "):].split(",")[0]
    if what == "reconfigured":
        return detail or "reconfigured"
    if what == "request-op":
        return "SAFEOP -> OP requested"
    if what == "ack-error":
        return "SAFEOP+ERROR acknowledged"
    return previous or "?"


def stop_reason(exc: BaseException | None) -> str:
    if exc is None:
        return "finished"
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted"
    return f"fault: {type(exc).__name__}: {exc}"
