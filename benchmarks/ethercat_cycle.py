"""How evenly the master keeps its period: the control loop at 1 kHz and 100 Hz on the emulated
segment, beside the same loop with the control step removed.

    python benchmarks/ethercat_cycle.py [--seconds 10] [--rates 1000,100] [--rt 50]
                                        (root: makes a network namespace)

Per rate and variant: the period between cycle starts (p50 / p99 / p99.9 / max), overruns
(a start more than one period late), the frame round trip, and the master's own work per
cycle (encode, SOEM calls, decode, controller, log: the cycle minus sleep and frame). The
variants:
  full  cranecat.session.loop.run_loop with the cranecat controller on the thesis path
  bare  the same EtherCatIO exchange, constant outputs, nothing else
so `full / bare` of the own cost per cycle is the cost the control step adds, and the period
figures show whether that cost disturbs the pacing. RT: SCHED_FIFO for the master and the
emulator when the process may (root); otherwise normal scheduling, said in the output.
Without root (no namespace) it says so and exits 0 with nothing measured.
"""
from __future__ import annotations

import argparse
import time
from array import array


class TimedIO:
    """Paces cycles (absolute deadlines) and records when each one starts, when its frame
    returns and how long the caller works until it asks for the next cycle."""

    def __init__(self, io, period_s: float):
        from cranecat.ethercat.cyclic import Ticker

        self.io = io
        self.ticker = Ticker(period_s)
        self.starts = array("d")
        self.returns = array("d")
        self.work_s = array("d")

    def exchange(self, outputs, now_s):
        if self.returns:
            self.work_s.append(time.perf_counter() - self.returns[-1])
        self.ticker.wait()
        self.starts.append(time.perf_counter())
        inputs = self.io.exchange(outputs, now_s)
        self.returns.append(time.perf_counter())
        return inputs

    def figures(self, period_s: float) -> dict:
        from cranecat.ethercat.cyclic import percentile

        periods = sorted((b - a) * 1e6 for a, b in zip(self.starts, self.starts[1:]))
        # The master's own time in cycle k: the exchange call without the frame's round
        # trip (encode, SOEM send/receive calls, decode) plus the caller's work until it asks
        # for cycle k+1 (controller, log). Sleeping and waiting for the frame are not in it.
        rtts = self.io.stats.rtts_s
        own = sorted((r - s - t + w) * 1e6
                      for s, r, t, w in zip(self.starts, self.returns, rtts, self.work_s))
        rtt = self.io.stats.summary()
        return {
            "cycles": len(self.starts), "p50": percentile(periods, 50), "p99": percentile(periods, 99),
            "p999": percentile(periods, 99.9), "max": periods[-1], "min": periods[0],
            "overruns": self.ticker.overruns,
            "late_half": sum(1 for p in periods if p > 1.5 * period_s * 1e6),
            "rtt_p50": rtt.p50_us, "rtt_p99": rtt.p99_us, "rtt_max": rtt.max_us,
            "wkc_errors": rtt.wkc_errors,
            "own_mean": sum(own) / len(own), "own_p99": percentile(own, 99),
        }


def run_variant(emu, variant: str, period_s: float, seconds: float) -> dict:
    from cranecat.control import ControlConfig, make_controller
    from cranecat.ethercat import BusConfig
    from cranecat.ethercat.io import ethercat_io
    from cranecat.sim import scenarios
    from cranecat.session.loop import run_loop

    options = BusConfig(period_s=period_s, watchdog_ms=max(50.0, 5000 * period_s))
    with ethercat_io(emu.iface, options, netns=emu.segment.namespace, pace=False) as io:
        timed = TimedIO(io, period_s)
        if variant == "full":
            config = ControlConfig.load(None, "cranecat")
            ctrl = make_controller("cranecat", config, dt=period_s)
            run_loop(timed, ctrl, scenarios.path_scenario(config), period_s, duration_s=seconds)
        else:
            outputs = {"output_slave": {}, "input_slave": {}}
            for k in range(int(round(seconds / period_s)) + 1):
                timed.exchange(outputs, k * period_s)
        return timed.figures(period_s)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=10.0, help="length of each run (default 10 s)")
    p.add_argument("--rates", default="1000,100", help="loop rates in Hz (default 1000,100)")
    p.add_argument("--rt", type=int, metavar="PRIO", default=50,
                   help="SCHED_FIFO priority of the master (emulator: PRIO-1); 0 = normal scheduling")
    args = p.parse_args(argv)

    from cranecat.sandbox.emulator import emulated_segment
    from cranecat.netns import namespace_support
    from cranecat.realtime import fifo_priority, set_fifo

    reason = namespace_support()
    if reason:
        print(f"ethercat_cycle: skipped, {reason}")
        return 0
    rates = [float(r) for r in args.rates.split(",")]
    rows = []
    with emulated_segment() as emu, fifo_priority(args.rt) as rt_on:
        if rt_on:
            set_fifo(emu.process.pid, max(1, args.rt - 1))
        sched = (f"SCHED_FIFO master {args.rt} / emulator {max(1, args.rt - 1)}" if rt_on
                 else "normal scheduling (no SCHED_FIFO)")
        print(f"EtherCAT cycle, pysoem master <-> cranecat emu over veth, {sched}, {args.seconds:g} s per run")
        for rate in rates:
            period = 1.0 / rate
            for variant in ("full", "bare"):
                f = run_variant(emu, variant, period, args.seconds)
                rows.append((rate, variant, f))
                print(f"  {rate:6.0f} Hz {variant:<4}  cycles {f['cycles']:6d}  period us: p50 {f['p50']:7.1f}  "
                      f"p99 {f['p99']:7.1f}  p99.9 {f['p999']:7.1f}  max {f['max']:7.1f}  "
                      f"overruns {f['overruns']}  >1.5 periods {f['late_half']}")
                print(f"  {'':9} {'':<4}  round trip us: p50 {f['rtt_p50']:6.1f}  p99 {f['rtt_p99']:6.1f}  "
                      f"max {f['rtt_max']:7.1f}  WKC errors {f['wkc_errors']}  "
                      f"master own us: mean {f['own_mean']:6.1f}  p99 {f['own_p99']:6.1f}")
    print("ratios full / bare (the control step's share of the master's cost):")
    for rate in rates:
        full = next(f for r, v, f in rows if r == rate and v == "full")
        bare = next(f for r, v, f in rows if r == rate and v == "bare")
        print(f"  {rate:6.0f} Hz  own cost {full['own_mean'] / bare['own_mean']:5.2f}x  "
              f"({full['own_mean']:.1f} vs {bare['own_mean']:.1f} us, "
              f"{100 * full['own_mean'] * rate / 1e6:.1f}% of the period)  "
              f"period p99 {full['p99'] / bare['p99']:5.3f}x  p99.9 {full['p999'] / bare['p999']:5.3f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
