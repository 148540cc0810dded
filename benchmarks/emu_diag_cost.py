"""What the diag serial ports cost the emulator: one 1 ms application step of both slaves'
firmware (host build) with and without the firmware's diag channel on a pty.

    python benchmarks/emu_diag_cost.py [--steps 3000] [--rounds 4]

The difference is the firmware's own diag work (VAL/STA/ESC formatting, request parsing,
per-iteration bookkeeping) plus the pty bridge's pump; runs alternate so load drifts hit
both. No root needed (no network).
"""
from __future__ import annotations

import argparse
import statistics
import time


def step_cost_us(diag_pty: bool, steps: int) -> float:
    from cranecat.emu.apps import PdiPort, PlantSetup
    from cranecat.emu.build import build_segment

    emu = build_segment(app="plant", plant_setup=PlantSetup(diag_pty=diag_pty))
    ports = {s.key: PdiPort(s) for s in emu.segment.slaves}
    try:
        for k in range(200):                        # boot and settle
            for key, app in emu.applications.items():
                app.step(ports[key], k * 0.001)
        t0 = time.perf_counter()
        for k in range(200, 200 + steps):
            for key, app in emu.applications.items():
                app.step(ports[key], k * 0.001)
        return (time.perf_counter() - t0) / steps * 1e6
    finally:
        emu.close_applications()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--rounds", type=int, default=4)
    args = p.parse_args(argv)
    without, with_pty = [], []
    for _ in range(args.rounds):
        without.append(step_cost_us(False, args.steps))
        with_pty.append(step_cost_us(True, args.steps))
    a, b = statistics.median(without), statistics.median(with_pty)
    print(f"emulator application step (both firmwares, 1 ms of firmware time), median of {args.rounds} x "
          f"{args.steps} steps:")
    print(f"  without diag:        {a:6.1f} us   (runs: {', '.join(f'{v:.0f}' for v in without)})")
    print(f"  with diag on a pty:  {b:6.1f} us   (runs: {', '.join(f'{v:.0f}' for v in with_pty)})")
    print(f"  ratio {b / a:.2f}x, +{b - a:.1f} us per 1 ms step ({(b - a) / 10:.1f}% of the step period)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
