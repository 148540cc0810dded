"""`cranecat sim`: run the control loop against the simulated plant; CSV, PNGs, error summary."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from cranecat.cli.main import CliError
from cranecat.cli.paths import input_file, output_dir, positive_seconds
from cranecat.cli.summary import finite, print_summary
from cranecat.hmi.station import add_arguments as add_station_arguments

DT_CHOICES = (0.01, 0.001)


def register(subparsers, summary: str) -> None:
    p = subparsers.add_parser("sim", help=summary, description=summary)
    p.add_argument("--scenario", required=True, choices=("path", "heave", "joystick-script"),
                   help="path: thesis path (58.5 s); heave: hold under tilt waves; joystick-script: "
                        "scripted Manual + Cartesian joystick session with a sensor fault")
    p.add_argument("--controller", default="cranecat", choices=("seed", "cranecat"),
                   help="cranecat (default): the improved controller; seed: the PLC as it ran, quirks included")
    p.add_argument("--out", type=Path, default=Path("out/sim"),
                   help="output directory (created; default out/sim)")
    p.add_argument("--dt", type=float, default=0.01, help="loop period in s: 0.01 (default) or 0.001")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S seconds")
    p.add_argument("--plant", type=Path, default=None, help="plant parameter TOML (default: packaged)")
    p.add_argument("--config", type=Path, default=None, help="controller config TOML (default: packaged)")
    p.add_argument("--seed", type=int, default=0, help="plant noise seed (default 0)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    p.add_argument("--realtime", action="store_true",
                   help="one cycle per period of wall-clock time (implied by --hmi)")
    add_station_arguments(p, "OUT/SCENARIO_CONTROLLER.mcap")
    p.set_defaults(func=run)


class _Progress:
    """Simulated time on stderr: a live line on a terminal, a line per 20 % otherwise."""

    def __init__(self):
        self.tty = sys.stderr.isatty()
        self.next_fraction = 0.2

    def __call__(self, now: float, duration: float) -> None:
        done = now >= duration - 1e-9
        if self.tty:
            print(f"\rsim {now:6.1f} / {duration:.1f} s", end="\n" if done else "", file=sys.stderr, flush=True)
        elif now >= self.next_fraction * duration - 1e-9 or done:
            print(f"sim {now:.1f} / {duration:.1f} s", file=sys.stderr, flush=True)
            self.next_fraction += 0.2


LONG_RUN_S = 10.0     # simulated seconds above which progress is shown


def run(args) -> int:
    # Every argument and path is checked before the (slow) imports and the run.
    if not any(abs(args.dt - d) < 1e-12 for d in DT_CHOICES):
        raise CliError(f"--dt must be 0.01 or 0.001, got {args.dt}")
    positive_seconds(args.duration)
    if args.plant is not None:
        input_file(args.plant, "plant parameter file")
    if args.config is not None:
        input_file(args.config, "controller config")
    output_dir(args.out)

    from cranecat.sim.plots import write_plots
    from cranecat.sim.runner import simulate

    from cranecat.hmi.station import operator_station, record_path

    stem = f"{args.scenario}_{args.controller}"
    # ConfigError / PlantParamsError are CranecatErrors (exit 2): main() prints them.
    with operator_station(args, record_path(args, args.out / f"{stem}.mcap"), "sim") as hooks:
        result = simulate(args.scenario, args.controller, dt=args.dt, plant=args.plant, config=args.config,
                          duration_s=args.duration, seed=args.seed, hooks=hooks, realtime=args.hmi or args.realtime,
                          progress=_Progress() if (args.duration or LONG_RUN_S + 1) > LONG_RUN_S else None)
    args.out.mkdir(parents=True, exist_ok=True)
    csv_path = args.out / f"{stem}.csv"
    result.log.write_csv(csv_path)
    files = [csv_path]
    if not args.no_plots:
        files += write_plots(result.log, result.scenario, args.out)
    summary_path = args.out / f"{stem}_summary.json"
    summary = dict(result.summary, files=[str(f) for f in [*files, summary_path]])
    summary_path.write_text(json.dumps(finite(summary), indent=2) + "\n")
    if args.json:
        print(json.dumps(finite(summary), indent=2))
    else:
        print_summary(summary, transport="in-process simulation", basis="true tool point",
                      files=summary["files"])
    return 0
