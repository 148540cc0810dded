"""A recording as the simulator's CycleLog (for the plots) and as flat CSV tables."""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

from .reader import Recording

SERVO_NAMES = ("slew", "jib", "rotator", "boom", "claw", "telescope")
NAN = math.nan


@dataclass
class RunTiming:
    t: list[float] = field(default_factory=list)
    period_us: list[float] = field(default_factory=list)
    rtt_us: list[float] = field(default_factory=list)       # empty without a bus


def _f(v) -> float:
    return NAN if v is None else float(v)


def events(rec: Recording) -> list[dict]:
    return rec.topic("/bus/events")


def timing(rec: Recording) -> RunTiming:
    out = RunTiming()
    for m in rec.topic("/pdo/frames"):
        out.t.append(m["t"])
        out.period_us.append(_f(m["period_us"]))
        if m["rtt_us"] is not None:
            out.rtt_us.append(m["rtt_us"])
    return out


def to_cycle_log(rec: Recording):
    """The recording's cycles as a cranecat.sim.log.CycleLog (same columns as `cranecat sim`)."""
    from cranecat.control.base import MODE_CODES
    from cranecat.kinematics import forward_xyz
    from cranecat.sim.log import COLUMNS, CycleLog
    from cranecat.session.loop import ground_point

    run = rec.metadata.get("run", {})
    log = CycleLog(controller=run.get("controller", "?"), scenario=run.get("scenario", "?"),
                   dt=float(run.get("dt_s", "nan")))
    c = log.columns
    decoded = {m["cycle"]: m for m in rec.topic("/pdo/decoded")}
    truth = {m["cycle"]: m for m in rec.topic("/sim/truth")}
    for s in rec.topic("/controller/state"):
        k = s["cycle"]
        d = decoded.get(k, {})
        applied_rec = (d.get("in") or {}).get("output_slave")
        inp = (d.get("in") or {}).get("input_slave")
        q_ref = s["q_ref"] or [None] * 4
        pos_ref = s["pos_ref"] or [None] * 3
        u = (s["u"] or [None] * 4)[:4] + [None] * max(0, 4 - len(s["u"] or [None] * 4))
        tr = truth.get(k)
        if tr is not None:
            q_true = [_f(v) for v in tr["q"]]
            tilt_true = _f(tr["tilt_deg"])
            pos_true = forward_xyz(*q_true)
            ground = ground_point(pos_true, math.radians(tilt_true))
        else:
            q_true, tilt_true, pos_true, ground = [NAN] * 4, NAN, (NAN,) * 3, (NAN,) * 3
        row = [s["t"], MODE_CODES[s["mode"]], int(s["sensors_ok"]), int(s["ik_ok"]), int(s["heave_active"]),
               int(s["path_running"])]
        row += [_f(v) for v in s["q"]] + [_f(v) for v in q_ref]
        row += [_f(v) for v in s["pos"]] + [_f(v) for v in pos_ref]
        row += [_f(v) for v in u]
        row += list(s["counts"])
        row += [applied_rec[f"applied_{n}"] if applied_rec else 0 for n in SERVO_NAMES]
        row += [_f(s["tilt_deg"]), _f(inp["tilt_deg"]) if inp else NAN, tilt_true]
        row += list(q_true) + list(pos_true) + list(ground)
        for name, value in zip(COLUMNS, row):
            c[name].append(value)
    return log


def _flatten(prefix: str, value, out: dict) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else k, v, out)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _flatten(f"{prefix}.{i}", v, out)
    else:
        out[prefix] = value


def write_csv(rec: Recording, out_dir: Path) -> list[Path]:
    """One CSV per topic, nested fields flattened to dotted column names."""
    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    for topic, messages in rec.messages.items():
        rows = []
        for m in messages:
            flat: dict = {}
            _flatten("", m, flat)
            rows.append(flat)
        columns: dict = {}
        for r in rows:
            columns.update(dict.fromkeys(r))
        path = out_dir / (topic.strip("/").replace("/", "_") + ".csv")
        tmp = path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(columns), restval="")
            writer.writeheader()
            for r in rows:
                writer.writerow({k: ("" if v is None else v) for k, v in r.items()})
        tmp.replace(path)
        files.append(path)
    return files
