"""Round-trip time of one process-data cycle: pysoem master <-> emulated segment over veth.

    python benchmarks/ethercat_rtt.py [--cycles 10000] [--period-ms 1]     (root: makes a netns)

Prints the RTT distribution (percentiles and a histogram), the working-counter error count
and the cycle lateness. Needs root; without it, says so and exits 0 with nothing measured.
"""
from __future__ import annotations

import argparse
import sys
import time


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cycles", type=int, default=10_000)
    p.add_argument("--period-ms", type=float, default=1.0)
    p.add_argument("--unpaced", action="store_true", help="back-to-back cycles (pure RTT, no sleeping)")
    p.add_argument("--rt", type=int, metavar="PRIO", default=0,
                   help="SCHED_FIFO priority for master (PRIO) and emulator (PRIO-1); 0 = normal scheduling")
    args = p.parse_args(argv)

    from cranecat.ethercat import BusConfig
    from cranecat.sandbox.emulator import emulated_segment
    from cranecat.ethercat.io import EtherCatIO
    from cranecat.netns import namespace_support
    from cranecat.ethercat.pysoem_bus import PysoemBus
    from cranecat.realtime import fifo_priority, set_fifo

    reason = namespace_support()
    if reason:
        print(f"ethercat_rtt: skipped, {reason}")
        return 0
    period = args.period_ms / 1000.0
    with emulated_segment() as emu, fifo_priority(args.rt):
        if args.rt:
            set_fifo(emu.process.pid, max(1, args.rt - 1))
        bus = PysoemBus(emu.iface, BusConfig(period_s=period, watchdog_ms=max(50.0, 5 * args.period_ms)),
                        netns=emu.segment.namespace)
        bus.open()
        try:
            bus.config()
            bus.request_op()
            io = EtherCatIO(bus, pace=not args.unpaced)
            outputs = {"output_slave": {}, "input_slave": {}}
            start = time.perf_counter()
            for k in range(args.cycles):
                io.exchange(outputs, k * period)
            elapsed = time.perf_counter() - start
        finally:
            bus.close()
    s = io.stats.summary()
    mode = "unpaced" if args.unpaced else f"period {args.period_ms:g} ms"
    mode += (f", SCHED_FIFO master {args.rt} / emulator {max(1, args.rt - 1)}" if args.rt
             else ", master normal scheduling (emulator: its own default)")
    print(f"EtherCAT round trip, pysoem {__import__('pysoem').__version__} <-> cranecat emu over veth, {mode}")
    for line in s.lines():
        print("  " + line)
    print(f"  achieved rate {args.cycles / elapsed:.0f} cycles/s, max start lateness "
          f"{io.stats.max_late_s * 1e6:.0f} us, overruns {io.overruns}")
    print("  histogram (us):")
    for label, count in io.stats.histogram():
        bar = "#" * round(50 * count / max(1, s.cycles))
        print(f"    {label:>10} {count:7d} {bar}")
    return 0 if s.wkc_errors == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
