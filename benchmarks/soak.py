"""Soak: a control session on the emulated segment with a random fault every 5-20 s.

    python benchmarks/soak.py run [--minutes 10] [--seed 1] [--period-ms 10] [--rt 40]
                                                                   (root: makes a netns)

The crane controller runs the thesis path (looped) through the real pysoem master against
`cranecat emu` for the whole time; the soak injects, at random, a segment stall (SIGSTOP of
the emulator, 10 ms .. 5 s), an emulator kill + restart (every slave power-cycled), a link
flap (the emulator's veth down 50 ms .. 1 s) or lost replies (drop-replies 1 .. 20), each
advanced between cycles (cranecat.sandbox.faults). Prints: faults injected, recoveries,
worst recovery time after the segment answers again (goal <= 100 ms), cycles over 2 periods
outside faults (goal 0), WKC errors per fault. Needs root; without it, says so and exits 0.
"""
from __future__ import annotations

import argparse
import logging
import math
import random
import sys
import time
from collections import defaultdict
from dataclasses import dataclass, field, replace

FAULT_KINDS = ("stall", "kill+restart", "flap", "drop")
RECOVERY_GOAL_S = 0.100
#: After a fault ends the cycle may still be recovering; it counts as "in the fault" until the
#: inputs are valid again, plus this margin.
SETTLE_MARGIN_S = 0.1


@dataclass
class Injected:
    kind: str
    detail: str
    start_s: float
    end_s: float | None = None
    wkc_before: int = 0
    wkc_errors: int = 0
    recovered_s: float | None = None      # when the inputs were all valid again
    after_answer_s: float | None = None   # recovery time after the segment answered
    outage_cycles: int = 0


@dataclass
class SoakRecord:
    cycle_ends: list[float] = field(default_factory=list)
    faults: list[Injected] = field(default_factory=list)


class SoakIO:
    """SlaveIO around EtherCatIO: schedules and advances faults, records cycle times."""

    def __init__(self, io, faults, rng: random.Random, record: SoakRecord):
        from cranecat.sandbox.faults import FaultRunner

        self._runner_cls = FaultRunner
        self.io, self.faults, self.rng, self.record = io, faults, rng, record
        self.runner = None
        self.current: Injected | None = None
        self.next_at = time.monotonic() + rng.uniform(5.0, 20.0)
        self.truth = None

    def _pick(self):
        kind = self.rng.choice(FAULT_KINDS)
        if kind == "stall":
            seconds = math.exp(self.rng.uniform(math.log(0.01), math.log(5.0)))
            return kind, f"{seconds * 1000:.0f} ms", self.faults.stall(seconds)
        if kind == "kill+restart":
            return kind, "gap 100 ms", self.faults.kill_restart(0.1)
        if kind == "flap":
            down = self.rng.uniform(0.05, 1.0)
            return kind, f"down {down * 1000:.0f} ms", self.faults.flap(down)
        frames = self.rng.randint(1, 20)
        return kind, f"{frames} replies", self.faults.drop(frames)

    def exchange(self, outputs, now_s):
        now = time.monotonic()
        if self.runner is None and now >= self.next_at:
            kind, detail, fault = self._pick()
            self.runner = self._runner_cls(fault)
            self.current = Injected(kind, detail, now, wkc_before=self.io.stats.wkc_errors)
            self.record.faults.append(self.current)
        if self.runner is not None:
            self.runner.step()
            if self.runner.done:
                self.current.end_s = self.runner.ended_s
                self.runner = None
                self.next_at = time.monotonic() + self.rng.uniform(5.0, 20.0)
        inputs = self.io.exchange(outputs, now_s)
        self.record.cycle_ends.append(time.monotonic())
        return inputs


def _attribute(record: SoakRecord, outages, wkc_total: int) -> None:
    """Match outages and WKC errors to the fault each followed."""
    faults = record.faults
    for i, f in enumerate(faults):
        later = faults[i + 1].start_s if i + 1 < len(faults) else math.inf
        f.wkc_errors = (faults[i + 1].wkc_before if i + 1 < len(faults) else wkc_total) - f.wkc_before
        mine = [o for o in outages if f.start_s <= o.end_s < later]
        if f.end_s is None:
            continue
        if not mine:
            f.recovered_s = f.end_s          # the loop never lost its inputs
            f.after_answer_s = 0.0
            continue
        f.recovered_s = max(o.end_s for o in mine)
        f.after_answer_s = max(o.after_answer_s for o in mine)
        f.outage_cycles = sum(o.cycles for o in mine)


def _late_outside_faults(record: SoakRecord, period_s: float) -> tuple[list[str], int]:
    """Cycle intervals over 2 periods outside every fault window (described), and the count inside."""
    windows = [(f.start_s, (f.recovered_s or f.end_s or math.inf) + SETTLE_MARGIN_S) for f in record.faults]
    late: list[str] = []
    inside = 0
    ends = record.cycle_ends
    t0 = ends[0] if ends else 0.0
    for a, b in zip(ends, ends[1:]):
        if b - a <= 2 * period_s:
            continue
        if any(lo <= a <= hi or lo <= b <= hi for lo, hi in windows):
            inside += 1
            continue
        nearest = min(record.faults, key=lambda f: abs(f.start_s - b), default=None)
        where = ""
        if nearest is not None:
            where = f", {b - nearest.start_s:+.2f} s from the {nearest.kind} at {nearest.start_s - t0:.1f} s"
        late.append(f"{(b - a) * 1000:.0f} ms at {b - t0:.1f} s{where}")
    return late, inside


def soak(minutes: float, seed: int, period_ms: float, rt: int) -> int:
    from cranecat.control import ControlConfig, make_controller
    from cranecat.ethercat.bus import BusConfig
    from cranecat.sandbox.faults import FaultInjector
    from cranecat.ethercat.io import EtherCatIO
    from cranecat.netns import namespace_support, veth_segment
    from cranecat.ethercat.pysoem_bus import PysoemBus
    from cranecat.realtime import fifo_priority, steady_gc
    from cranecat.sim import scenarios as sc
    from cranecat.session.loop import run_loop

    reason = namespace_support()
    if reason:
        print(f"soak: skipped, {reason}")
        return 0
    logging.getLogger("cranecat.ethercat.io").setLevel(logging.ERROR)   # the events are counted here
    period = period_ms / 1000.0
    duration = minutes * 60.0
    config = ControlConfig.load(None, "cranecat")
    base = sc.path_scenario(config)
    scenario = replace(base, name="soak-path", duration_s=duration,
                       operator=lambda t: base.operator(t % base.duration_s), task_start_s=None,
                       task_end_s=None, task_offset=None)
    rng = random.Random(seed)
    record = SoakRecord()
    print(f"soak: {minutes:g} min of `run` (cranecat controller, thesis path looped) at {period_ms:g} ms, "
          f"a random fault every 5-20 s (seed {seed})", flush=True)
    with veth_segment("cs") as segment, FaultInjector(segment, rt_priority=max(1, rt - 1) if rt else None) as faults:
        bus = PysoemBus(faults.iface, BusConfig(period_s=period), netns=segment.namespace)
        bus.open()
        try:
            bus.config()
            bus.request_op()
            io = EtherCatIO(bus)
            soak_io = SoakIO(io, faults, rng, record)
            controller = make_controller("cranecat", config, dt=period)
            last = [time.monotonic()]

            def progress(now_s, total_s):
                if time.monotonic() - last[0] >= 60.0 or now_s >= total_s - 1e-9:
                    last[0] = time.monotonic()
                    print(f"  {now_s / 60:4.1f} min: {len(record.faults)} faults, "
                          f"{io.stats.wkc_errors} WKC errors", flush=True)

            with fifo_priority(rt), steady_gc():
                run_loop(soak_io, controller, scenario, period, progress=progress)
            states = [s.state for s in bus.state()]
        finally:
            bus.close()
    summary = io.stats.summary()
    _attribute(record, io.outages, summary.wkc_errors)
    late, inside = _late_outside_faults(record, period)
    _report(record, summary, late, inside, states, bus.stale_frames, bus.foreign_replies)
    return 0


def _report(record: SoakRecord, summary, late: int, inside: int, states, stale: int, foreign: int) -> None:
    from cranecat.ethercat.states import state_name

    faults = [f for f in record.faults if f.end_s is not None]
    recovered = [f for f in faults if f.recovered_s is not None]
    print()
    print(f"cycles {summary.cycles}, WKC errors {summary.wkc_errors}, lost frames {summary.lost_frames}; "
          f"stale replies drained {stale}, foreign replies discarded {foreign}")
    print(f"final states: {', '.join(state_name(s) for s in states)}")
    print(f"faults injected: {len(faults)} ("
          + ", ".join(f"{k} {sum(f.kind == k for f in faults)}" for k in FAULT_KINDS) + ")")
    print(f"recoveries: {len(recovered)} of {len(faults)}")
    by_kind = defaultdict(list)
    for f in faults:
        by_kind[f.kind].append(f)
    print("per kind: worst recovery after the segment answers / WKC errors per fault (mean, max):")
    for kind in FAULT_KINDS:
        fs = by_kind.get(kind, [])
        if not fs:
            continue
        worst = max((f.after_answer_s or 0.0) for f in fs)
        errors = [f.wkc_errors for f in fs]
        print(f"  {kind:13s} n={len(fs):3d}  worst recovery {worst * 1000:6.1f} ms  "
              f"WKC errors mean {sum(errors) / len(errors):6.1f}  max {max(errors)}")
    worst = max(((f.after_answer_s or 0.0), f) for f in faults) if faults else (0.0, None)
    if worst[1] is not None:
        print(f"worst recovery time after the segment answers: {worst[0] * 1000:.1f} ms "
              f"({worst[1].kind} {worst[1].detail}; goal <= {RECOVERY_GOAL_S * 1000:.0f} ms)")
    print(f"cycles over 2 periods outside faults: {len(late)} (inside fault windows: {inside}; goal 0 outside)")
    for line in late[:10]:
        print(f"  {line}")
    print(f"goal met: every fault recovered {'yes' if len(recovered) == len(faults) else 'NO'}, "
          f"worst recovery <= 100 ms {'yes' if worst[0] <= RECOVERY_GOAL_S else 'NO'}, "
          f"no late cycle outside faults {'yes' if not late else 'NO'}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run the soak against the emulated segment")
    r.add_argument("--minutes", type=float, default=10.0, help="length of the session (default 10)")
    r.add_argument("--seed", type=int, default=1, help="random seed of the fault schedule")
    r.add_argument("--period-ms", type=float, default=10.0, help="cycle period (default 10 ms)")
    r.add_argument("--rt", type=int, default=40, metavar="PRIO",
                   help="SCHED_FIFO priority of the master (emulator PRIO-1); 0 = normal (default 40)")
    args = p.parse_args(argv)
    if args.minutes <= 0:
        p.error("--minutes must be positive")
    return soak(args.minutes, args.seed, args.period_ms, args.rt)


if __name__ == "__main__":
    sys.exit(main())
