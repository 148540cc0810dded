"""How much faster than real time `cranecat sim --scenario path` runs on the firmware-driven plant.

Runs the thesis path (63.5 s of simulated time, both slaves' firmware built for the host,
10 ms loop) in this process, as `cranecat sim` does minus the file output, and prints the
simulated / elapsed ratio by wall clock and by this process's CPU time (the CPU figure is
the one a loaded, shared machine does not distort), plus where the time goes.

    tools/env.sh python benchmarks/sim_speed.py [--controller cranecat|seed] [--runs N]

Goal: >= 10x real time.
"""
from __future__ import annotations

import argparse
import time

from cranecat.sim.runner import simulate

GOAL = 10.0


def one_run(controller: str) -> tuple[float, float, float, int]:
    import cranecat.emu.firmware_slaves as fs

    iterations = {"n": 0}
    original = fs.FirmwareSlave.run_until

    def counting(self, t_s):
        n = original(self, t_s)
        iterations["n"] += n
        return n

    fs.FirmwareSlave.run_until = counting
    try:
        wall0, cpu0 = time.perf_counter(), time.process_time()
        result = simulate("path", controller)
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    finally:
        fs.FirmwareSlave.run_until = original
    simulated = result.log.columns["t"][-1]
    return simulated, wall, cpu, iterations["n"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", choices=("cranecat", "seed"), default="cranecat")
    parser.add_argument("--runs", type=int, default=3, help="best of N (default 3)")
    args = parser.parse_args()
    simulate("path", args.controller, duration_s=0.5)          # library load, lookup tables
    best = None
    for k in range(args.runs):
        simulated, wall, cpu, iterations = one_run(args.controller)
        print(f"run {k + 1}: {simulated:.1f} s simulated in {wall:.2f} s wall ({simulated / wall:.1f}x), "
              f"{cpu:.2f} s CPU ({simulated / cpu:.1f}x); {iterations} firmware loop iterations "
              f"({iterations / simulated:.0f}/s of firmware time, both slaves)")
        if best is None or cpu < best[2]:
            best = (simulated, wall, cpu)
    simulated, wall, cpu = best
    ratio = simulated / cpu
    print(f"sim speed ({args.controller}, path): {ratio:.1f}x real time by CPU time, "
          f"{simulated / wall:.1f}x by wall clock (best of {args.runs}; goal >= {GOAL:g}x) "
          f"{'ok' if ratio >= GOAL else 'MISSED'}")


if __name__ == "__main__":
    main()
