"""Recorder: every cycle of a run into an MCAP file with JSON-schema channels.

The loop thread only appends the cycle to a queue. A writer thread serialises, writes and
closes a chunk every FLUSH_S, so a run that is killed leaves a file that is readable up to
its last flushed chunk (cranecat.record.reader reads such a file); a run that ends
normally, is interrupted or faults gets the summary section and a clean end.
"""
from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from collections import deque
from pathlib import Path
from typing import Any

from cranecat.errors import DeviceIOError

from .observer import Cycle, LoopHooks, Observer
from .schemas import TOPICS, schema_bytes

FLUSH_S = 0.25              # a chunk at least this often: what a kill can lose
CHUNK_BYTES = 256 * 1024    # or when the chunk grows this large
QUEUE_LIMIT = 20000         # cycles waiting for the writer; beyond it cycles are counted as dropped


class RecordError(DeviceIOError):
    """The recording file could not be written."""


def _num(x):
    """JSON has no NaN / inf: null."""
    return x if x == x and x not in (math.inf, -math.inf) else None


def _nums(values):
    return None if values is None else [_num(float(v)) for v in values]


def _record(rec: dict | None):
    if rec is None:
        return None
    return {k: (_num(v) if isinstance(v, float) else v) for k, v in rec.items()}


class Recorder(Observer):
    """Observer that writes the cycles to `path` (MCAP, zstd chunks)."""

    def __init__(self, path: Path, metadata: dict | None = None, flush_s: float = FLUSH_S):
        self.path = Path(path)
        self.metadata = {k: str(v) for k, v in (metadata or {}).items()}
        self.flush_s = flush_s
        self.cycles_written = 0
        self.dropped = 0
        self._queue: deque = deque()
        self._wake = threading.Event()
        self._done = False
        self._thread: threading.Thread | None = None
        self._writer: Any = None          # mcap.writer.Writer once begun
        self._stream: Any = None
        self._channels: dict[str, int] = {}
        self._codecs: Any = None
        self._t0_ns = 0
        self._error: BaseException | None = None
        self._prev_hmi = None

    # -- Observer ----------------------------------------------------------------------------
    def begin(self, hooks: LoopHooks) -> None:
        from mcap.writer import CompressionType, Writer

        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._stream = open(self.path, "wb")
        except OSError as exc:
            raise RecordError(f"cannot write the recording {self.path}: {exc.strerror}") from None
        self._writer = Writer(self._stream, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="cranecat")
        for topic in TOPICS:
            if topic == "/sim/truth" and not hasattr(hooks.io, "truth"):
                continue
            schema_id = self._writer.register_schema(TOPICS[topic][0], "jsonschema", schema_bytes(topic))
            self._channels[topic] = self._writer.register_channel(topic, "json", schema_id)
        from cranecat import __version__

        self._writer.add_metadata("run", {
            **self.metadata, "cranecat": __version__, "controller": getattr(hooks.controller, "name", "?"),
            "scenario": getattr(hooks.scenario, "name", "?"), "dt_s": repr(hooks.dt),
            "transport": hooks.transport, "argv": " ".join(sys.argv), "pid": str(os.getpid()),
            "start_unix_ns": str(time.time_ns())})
        self._writer.flush()
        self._t0_ns = time.time_ns()
        self._hooks = hooks
        self._thread = threading.Thread(target=self._run, name="cranecat-recorder", daemon=True)
        self._thread.start()
        self._queue.append(("event", 0, 0.0, time.time_ns(), "loop-start", None,
                            f"{hooks.transport}, period {hooks.dt * 1000:g} ms"))

    def helper_threads(self) -> list[int]:
        return [self._thread.native_id] if self._thread is not None and self._thread.native_id else []

    def cycle(self, cycle: Cycle) -> None:
        if len(self._queue) >= QUEUE_LIMIT:
            self.dropped += 1
            return
        self._queue.append(cycle)

    def end(self, reason: str) -> None:
        if self._thread is None:
            return                      # the loop never started: no file
        last = self._hooks.counters["cycles"]
        self._queue.append(("event", last, last * self._hooks.dt, time.time_ns(), "loop-stop", None, reason))
        self._done = True
        self._wake.set()
        self._thread.join()
        if self._error is None:
            self._writer.add_metadata("end", {"reason": reason, "cycles": str(self.cycles_written),
                                              "dropped_cycles": str(self.dropped)})
            self._writer.finish()
        self._stream.close()
        if self._error is not None:
            raise RecordError(f"recording {self.path} failed: {self._error}")

    # -- writer thread -----------------------------------------------------------------------
    def _run(self) -> None:
        try:
            while True:
                self._wake.wait(self.flush_s)
                self._wake.clear()
                self._drain()
                self._writer.flush()
                if self._done and not self._queue:
                    return
        except BaseException as exc:      # reported by end(); the loop must not die of it
            self._error = exc

    def _drain(self) -> None:
        queue = self._queue
        while queue:
            item = queue.popleft()
            if isinstance(item, tuple):
                _, k, t, wall, kind, slave, detail = item
                self._event(k, t, wall, kind, slave, detail)
            else:
                self._write_cycle(item)

    def _add(self, topic: str, t: float, wall_ns: int, message: dict, seq: int) -> None:
        channel = self._channels.get(topic)
        if channel is None:
            return
        data = json.dumps(message, separators=(",", ":"), allow_nan=False).encode()
        self._writer.add_message(channel, log_time=self._t0_ns + int(round(t * 1e9)), data=data,
                                 publish_time=wall_ns, sequence=seq & 0xFFFFFFFF)

    def _event(self, k: int, t: float, wall_ns: int, kind: str, slave, detail: str) -> None:
        self._add("/bus/events", t, wall_ns, {"cycle": k, "t": t, "kind": kind, "slave": slave,
                                              "detail": detail}, k)

    def _frames(self, c: Cycle):
        if c.frames is not None:
            raw_out, raw_in, wkc, expected = c.frames
            return ({k: v.hex() if v is not None else None for k, v in raw_out.items()},
                    {k: v.hex() if v is not None else None for k, v in raw_in.items()}, wkc, expected, "bus")
        if self._codecs is None:
            from cranecat.pdo import codec

            self._codecs = {(key, d): codec(key, d) for key in ("output_slave", "input_slave") for d in ("rx", "tx")}
        out = {k: self._codecs[(k, "rx")].encode_fast(v).hex() for k, v in c.outputs.items()}
        inp = {k: (self._codecs[(k, "tx")].encode_fast(v).hex() if v is not None else None)
               for k, v in c.inputs.items()}
        return out, inp, None, None, "re-encoded"

    def _write_cycle(self, c: Cycle) -> None:
        k, t, wall = c.k, c.t, c.wall_ns
        op: Any = c.op
        out: Any = c.out
        out_hex, in_hex, wkc, expected, source = self._frames(c)
        self._add("/pdo/frames", t, wall, {
            "cycle": k, "t": t, "out": out_hex, "in": in_hex, "wkc": wkc, "expected_wkc": expected,
            "rtt_us": _num(c.rtt_s * 1e6) if c.rtt_s is not None else None,
            "period_us": _num(c.period_s * 1e6), "source": source}, k)
        self._add("/pdo/decoded", t, wall, {
            "cycle": k, "t": t, "out": {key: _record(v) for key, v in c.outputs.items()},
            "in": {key: _record(v) for key, v in c.inputs.items()}}, k)
        self._add("/controller/state", t, wall, {
            "cycle": k, "t": t, "mode": out.mode, "sensors_ok": bool(out.sensors_ok), "ik_ok": bool(out.ik_ok),
            "heave_active": bool(out.heave_active), "path_running": bool(out.path_running),
            "path_finished": c.path_finished,
            "q": _nums(out.q), "q_ref": _nums(out.q_ref), "pos": _nums(out.pos), "pos_ref": _nums(out.pos_ref),
            "u": _nums(out.u), "counts": [int(v) for v in out.counts], "tilt_deg": _num(float(out.tilt_deg))}, k)
        self._add("/operator/input", t, wall, {
            "cycle": k, "t": t, "manual": op.manual, "auto": op.auto, "joystick_raw": list(op.joystick_raw),
            "button_left": op.button_left, "button_left_front": op.button_left_front,
            "button_right": op.button_right, "button_right_front": op.button_right_front,
            "path_mode": op.path_mode, "start_path": op.start_path, "heave": op.heave,
            "hmi": {name: c.hmi.get(name) for name in ("path_mode", "start_path", "heave")}}, k)
        if c.truth is not None:
            self._add("/sim/truth", t, wall, {"cycle": k, "t": t, "q": _nums(c.truth["q"]),
                                              "tilt_deg": _num(float(c.truth["tilt_deg"]))}, k)
        for kind, slave, detail in c.events:
            self._event(k, t, wall, kind, slave, detail)
        self.cycles_written += 1
