"""Fault injection against the real master: stalls, emulator restarts, link flaps.

Each case runs the cyclic exchange (10 ms) through EtherCatIO while a fault is injected at
process / link level (cranecat.sandbox.faults) and asserts that the master comes back to OP
by itself, quickly after the segment answers again, that the loop keeps its period during
and after the fault, that outputs are neutral while inputs are not fresh, and bounds the
working-counter errors. Master and emulator run at SCHED_FIFO (the master above the
emulator), as the other end-to-end tests do on this shared 2-core host.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import pytest

from cranecat.ethercat import AlState
from cranecat.ethercat.bus import BusConfig
from cranecat.sandbox.faults import FaultInjector, FaultRunner
from cranecat.ethercat.io import EtherCatIO
from cranecat.netns import veth_segment
from cranecat.ethercat.pysoem_bus import PysoemBus
from cranecat.pdo import codec, servo_limits

pytestmark = pytest.mark.usefixtures("needs_netns")

PERIOD_S = 0.01
MASTER_PRIORITY = 40
EMULATOR_PRIORITY = 39
SETTLE_S = 0.5           # clean cycles before the fault
AFTER_S = 1.5            # cycles after the fault: recovery, then the clean tail
TAIL_CYCLES = 50         # the last 0.5 s must be clean: all valid, at period
#: Recovery time after the segment answers again: the goal is 100 ms (benchmarks/soak.py
#: measures it); the test allows for scheduling noise on a shared CI host.
RECOVERY_LIMIT_S = 0.25
FULL = {name: int(hi) for name, lo, hi, neutral in servo_limits()}   # full deflection
NEUTRAL = {f"applied_{name.removeprefix('servo_')}": int(n) for name, lo, hi, n in servo_limits()}


@dataclass
class Cycle:
    end_s: float
    valid: bool
    output_slave_valid: bool
    wkc: int
    sent_neutral: bool


@dataclass
class Run:
    cycles: list[Cycle] = field(default_factory=list)
    fault_start_s: float = 0.0
    fault_end_s: float = 0.0

    def intervals(self, start_s: float, end_s: float) -> list[float]:
        ends = [c.end_s for c in self.cycles if start_s <= c.end_s <= end_s]
        return [b - a for a, b in zip(ends, ends[1:])]


@pytest.fixture
def faulty_segment(needs_netns):
    with veth_segment("cf") as segment, FaultInjector(segment, rt_priority=EMULATOR_PRIORITY) as faults:
        bus = PysoemBus(faults.iface, BusConfig(period_s=PERIOD_S), netns=segment.namespace)
        bus.open()
        try:
            bus.config()
            bus.request_op()
            yield faults, bus
        finally:
            bus.close()


def _run_with_fault(bus, fault) -> tuple[Run, EtherCatIO]:
    """Cycles for SETTLE_S, then with the fault advanced once per cycle, then AFTER_S more."""
    from cranecat.realtime import fifo_priority, steady_gc

    io = EtherCatIO(bus)
    run = Run()
    rx = codec("output_slave", "rx")
    sent = []
    original = bus.exchange

    def spy(raw):  # what really went out on the wire
        sent.append(rx.decode_fast(raw["output_slave"]))
        return original(raw)

    bus.exchange = spy
    runner = None
    start = time.monotonic()
    with fifo_priority(MASTER_PRIORITY), steady_gc():
        while runner is None or not runner.done or time.monotonic() < runner.ended_s + AFTER_S:
            if runner is None and time.monotonic() >= start + SETTLE_S:
                runner = FaultRunner(fault)
            if runner is not None:
                runner.step()
            inputs = io.exchange({"output_slave": FULL, "input_slave": {}}, 0.0)
            command = sent[-1]
            run.cycles.append(Cycle(time.monotonic(), all(v is not None for v in inputs.values()),
                                    inputs["output_slave"] is not None, bus._last_wkc,
                                    all(command[k] == NEUTRAL[f"applied_{k.removeprefix('servo_')}"]
                                        for k in FULL)))
    run.fault_start_s, run.fault_end_s = runner.started_s, runner.ended_s
    return run, io


def _assert_recovered(run: Run, io: EtherCatIO, bus, max_wkc_errors: int):
    summary = io.stats.summary()
    print(f"\n{summary.lines()[0]}; outages {[(o.cycles, round(o.after_answer_s * 1e3, 1)) for o in io.outages]}; "
          f"stale frames drained {bus.stale_frames}; overruns {io.overruns}")
    assert [s.state for s in bus.state()] == [AlState.OP, AlState.OP]
    tail = run.cycles[-TAIL_CYCLES:]
    assert all(c.valid for c in tail), "inputs not valid again in the last 0.5 s"
    assert not any(c.sent_neutral for c in tail), "outputs still forced neutral after recovery"
    # Back at its period: no interval in the tail over 2 periods (one late frame on a loaded
    # host excepted, which waits its receive window of 2 periods).
    tail_intervals = sorted(run.intervals(tail[0].end_s, tail[-1].end_s))
    assert tail_intervals[-2] < 2 * PERIOD_S and tail_intervals[-1] < 4 * PERIOD_S
    # During the fault the loop keeps running at about its period (the first lost frame waits
    # the full receive window, 2 periods); no cycle blocks for long.
    during = run.intervals(run.fault_start_s, run.fault_end_s + 0.3)
    assert during and max(during) < 5 * PERIOD_S, f"a cycle took {max(during) * 1e3:.0f} ms"
    assert len(during) >= 0.6 * (run.fault_end_s + 0.3 - run.fault_start_s) / PERIOD_S
    # Outputs neutral whenever the output slave's data were not fresh: from the third invalid
    # cycle in a row on.
    streak = 0
    for before, cycle in zip(run.cycles, run.cycles[1:]):
        streak = 0 if before.output_slave_valid else streak + 1
        if streak >= 2:
            assert cycle.sent_neutral, "a command went out although the inputs were stale"
    assert io.outages, "no outage recorded"
    worst = max(o.after_answer_s for o in io.outages)
    assert worst <= RECOVERY_LIMIT_S, f"recovery took {worst * 1e3:.0f} ms after the segment answered"
    assert summary.wkc_errors <= max_wkc_errors


@pytest.mark.parametrize("stall_ms", [50, 200, 1000, 5000])
def test_segment_stall_recovers(faulty_segment, stall_ms):
    faults, bus = faulty_segment
    run, io = _run_with_fault(bus, faults.stall(stall_ms / 1000))
    # One lost frame per period of the stall, plus the time the segment takes to answer its
    # backlog of queued frames (~0.2 ms each) before it answers the current one.
    _assert_recovered(run, io, bus, max_wkc_errors=1.1 * stall_ms / 1000 / PERIOD_S + 15)


def test_emulator_kill_and_restart_recovers(faulty_segment):
    faults, bus = faulty_segment
    run, io = _run_with_fault(bus, faults.kill_restart(0.1))
    outage_s = run.fault_end_s - run.fault_start_s   # until the new emulator said ready
    _assert_recovered(run, io, bus, max_wkc_errors=outage_s / PERIOD_S + 15)
    # All slaves came back power-cycled: re-found, re-configured, watchdog armed again.
    whats = [e.what for _, e in io.events]
    assert "reconfigured" in whats
    assert [bus.watchdog_ms(i) for i in range(2)] == [50.0, 50.0]


def test_ten_link_flaps_recover(faulty_segment):
    faults, bus = faulty_segment

    def flaps():
        for _ in range(10):
            yield from faults.flap(0.1)
            yield 0.3

    run, io = _run_with_fault(bus, flaps())
    # Frames are lost while the link is down and until the kernel reports it up again.
    _assert_recovered(run, io, bus, max_wkc_errors=(run.fault_end_s - run.fault_start_s) / PERIOD_S)
