"""Recording: VAL lines to CSV, everything else (ID, EVT, ESC, STA, RSP, link state,
warnings) to JSON lines beside it (<file>.events.jsonl).

CSV columns: host_time (Unix seconds), slave_ms, seq, device, then the TxPDO fields of the
device in YAML order (from the generated layout), then bit sub-fields as word.bit.
"""
from __future__ import annotations

import csv
import json
import time
from pathlib import Path

from .monitor import Monitor
from .protocol import Line
from .schema import DeviceSchema


def events_path(csv_path: Path) -> Path:
    p = Path(csv_path)
    return p.with_name(p.stem + ".events.jsonl")


class Recorder:
    def __init__(self, path: str | Path, wall_clock=time.time):
        self.path = Path(path)
        self.events_file = events_path(self.path)
        try:
            self._csv_fh = open(self.path, "w", newline="", encoding="ascii")
            self._ev_fh = open(self.events_file, "w", encoding="utf-8")
        except OSError as exc:
            raise OSError(f"cannot record to {self.path}: {exc.strerror or exc}") from exc
        self._csv = csv.writer(self._csv_fh)
        self._columns: list[str] | None = None
        self._device: str | None = None
        self.wall_clock = wall_clock
        self.rows = 0
        self.events = 0

    def attach(self, monitor: Monitor) -> None:
        monitor.listeners.append(self.on_line)

    def _header(self, device: str | None, schema: DeviceSchema | None, line: Line) -> None:
        if schema is not None:
            cols = list(schema.names)
            cols += [f"{f.name}.{b.name}" for f in schema.fields for b in f.bits]
        else:
            cols = list(line.keys)
        self._columns = cols
        self._device = device
        self._csv.writerow(["host_time", "slave_ms", "seq", "device"] + cols)

    def on_line(self, line: Line, monitor: Monitor) -> None:
        now = self.wall_clock()
        if line.tag == "VAL":
            dev = monitor.device
            schema = monitor.schemas.get(dev) if dev else None
            if self._columns is None:
                self._header(dev, schema, line)
            elif dev != self._device:
                self.note("device_changed", {"from": self._device, "to": dev,
                                             "detail": "CSV columns stay those of the first device"})
                self._device = dev
            row = [f"{now:.3f}", line.ms, line.seq, dev or ""]
            for col in self._columns or ():
                word, dot, bit = col.partition(".")
                if dot:
                    row.append(monitor.bits.get(word, {}).get(bit, "") if word in line.fields else "")
                else:
                    row.append(line.fields.get(col, ""))
            self._csv.writerow(row)
            self.rows += 1
            if self.rows % 50 == 0:
                self._csv_fh.flush()
            return
        rec = {"host_time": round(now, 3), "tag": line.tag, "seq": line.seq, "slave_ms": line.ms}
        rec.update(line.fields)
        self._write_event(rec)

    def note(self, kind: str, data: dict | None = None) -> None:
        """A host-side event (link state, warning, counters at exit)."""
        rec = {"host_time": round(self.wall_clock(), 3), "tag": "HOST", "kind": kind}
        if data:
            rec.update(data)
        self._write_event(rec)

    def _write_event(self, rec: dict) -> None:
        self._ev_fh.write(json.dumps(rec, sort_keys=False) + "\n")
        self._ev_fh.flush()
        self.events += 1

    def close(self) -> None:
        for fh in (self._csv_fh, self._ev_fh):
            try:
                fh.close()
            except OSError:
                pass
