"""`cranecat log FILE`: what a recorded run (MCAP) holds; CSV export and the plots from it."""
from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path


def register(subparsers, summary: str) -> None:
    p = subparsers.add_parser(
        "log", help=summary, description=summary + ". Reads files of run, demo and sim (also one "
        "whose process was killed: everything up to the last flushed chunk).")
    p.add_argument("file", type=Path, metavar="FILE", help="recording (.mcap)")
    p.add_argument("--csv", type=Path, metavar="DIR", help="write one CSV per channel into DIR")
    p.add_argument("--plots", type=Path, metavar="DIR",
                   help="draw the plots (Cartesian, joints, tilt, valves, timing, events) into DIR")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def summarise(rec) -> dict:
    from cranecat.ethercat.cyclic import percentile

    from cranecat.record.convert import timing

    states = rec.topic("/controller/state")
    modes = Counter(s["mode"] for s in states)
    times = timing(rec)
    periods = sorted(v for v in times.period_us if v is not None and v == v)
    rtts = sorted(times.rtt_us)

    def stats(values):
        if not values:
            return None
        return {"min": values[0], "p50": percentile(values, 50), "p99": percentile(values, 99), "max": values[-1]}

    events = rec.topic("/bus/events")
    run = rec.metadata.get("run", {})
    return {
        "file": str(rec.path), "complete": rec.complete, "end": rec.end_reason, "problem": rec.problem,
        "controller": run.get("controller"), "scenario": run.get("scenario"), "transport": run.get("transport"),
        "dt_s": float(run.get("dt_s", "nan")),
        "cycles": len(states),
        "duration_s": states[-1]["t"] - states[0]["t"] if states else 0.0,
        "messages": {t: len(m) for t, m in rec.messages.items()},
        "mode_cycles": dict(modes),
        "ik_failures": sum(1 for s in states if not s["ik_ok"]),
        "sensors_lost_cycles": sum(1 for s in states if not s["sensors_ok"]),
        "heave_active_cycles": sum(1 for s in states if s["heave_active"]),
        "path_running_cycles": sum(1 for s in states if s["path_running"]),
        "period_us": stats(periods), "rtt_us": stats(rtts),
        "events": dict(Counter(e["kind"] for e in events)),
        "event_list": events[:50],
    }


def _print(s: dict) -> None:
    state = "complete" if s["complete"] else f"INCOMPLETE ({s['problem'] or 'no footer'})"
    print(f"{s['file']}: {state}; end: {s['end']}")
    print(f"  {s['controller']} controller, scenario {s['scenario']}, {s['transport']}, "
          f"period {s['dt_s'] * 1000:g} ms: {s['cycles']} cycles ({s['duration_s']:.2f} s)")
    print("  modes: " + ", ".join(f"{m} {n}" for m, n in sorted(s["mode_cycles"].items())) +
          f"; IK failures {s['ik_failures']}, sensors lost {s['sensors_lost_cycles']}, "
          f"heave active {s['heave_active_cycles']}, path running {s['path_running_cycles']} cycles")
    for key, label in (("period_us", "cycle period"), ("rtt_us", "EtherCAT round trip")):
        v = s[key]
        if v:
            print(f"  {label} (us): min {v['min']:.0f}  p50 {v['p50']:.0f}  p99 {v['p99']:.0f}  max {v['max']:.0f}")
    print("  channels: " + ", ".join(f"{t} {n}" for t, n in s["messages"].items()))
    print("  events: " + (", ".join(f"{k} {n}" for k, n in s["events"].items()) or "none"))
    for e in s["event_list"][:20]:
        where = f" {e['slave']}" if e["slave"] else ""
        print(f"    t {e['t']:8.3f} s  cycle {e['cycle']:6d}  {e['kind']}{where}: {e['detail']}")
    if len(s["event_list"]) > 20:
        print(f"    ... ({sum(s['events'].values()) - 20} more)")


def run(args: argparse.Namespace) -> int:
    from cranecat.errors import DeviceIOError
    from cranecat.record.convert import events, timing, to_cycle_log, write_csv
    from cranecat.record.reader import read_recording

    rec = read_recording(args.file)
    summary = summarise(rec)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        _print(summary)
    written = []
    try:
        if args.csv:
            written += write_csv(rec, args.csv)
        if args.plots:
            from types import SimpleNamespace

            from cranecat.sim.plots import write_plots

            args.plots.mkdir(parents=True, exist_ok=True)
            log = to_cycle_log(rec)
            if len(log):
                # A recording carries no task definition: plots show the controller's own reference.
                written += write_plots(log, SimpleNamespace(task_start_s=None), args.plots,
                                       events=events(rec), timing=timing(rec))
    except OSError as exc:
        raise DeviceIOError(f"cannot write: {exc}") from None
    if not args.json:
        for f in written:
            print(f"  wrote {f}")
    return 0
