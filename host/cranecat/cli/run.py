"""`cranecat run --iface IF`: the crane control loop on a real (or emulated) EtherCAT segment."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cranecat.cli.main import CliError
from cranecat.cli.paths import input_file, output_dir, positive_seconds
from cranecat.cli.summary import DEFAULT_MAX_BUS_ERRORS, check_bus_faults, print_summary
from cranecat.hmi.station import add_arguments as add_station_arguments


def register(subparsers, summary: str) -> None:
    p = subparsers.add_parser(
        "run", help=summary, description=summary + ". Checks the bus against esi/segment.yaml "
        "(the crane: Beckhoff control box EK1818 + EL3255, then the output and the input slave; "
        "--segment bench: only our two slaves), goes to OP and runs the controller every period; "
        "the operator is the control box (selectors, joysticks, buttons; lamps red while a selector "
        "is on, green otherwise); logs like `cranecat sim`.")
    p.add_argument("--iface", required=True, help="network interface of the EtherCAT segment")
    p.add_argument("--mode", choices=["manual", "auto", "path"], default="path",
                   help="manual: joystick to valves; auto: Cartesian joystick (with --heave and no "
                        "joystick: hold a point while the frame tilts); path: the thesis path (default)")
    p.add_argument("--heave", action="store_true", help="heave (tilt) compensation on")
    p.add_argument("--segment", choices=["crane", "bench"], default="crane",
                   help="crane (default): all four slaves of esi/segment.yaml; bench: the two cranecat "
                        "slaves without the control box")
    p.add_argument("--operator", choices=["box", "gamepad", "script"], default=None,
                   help="who drives: box = the control box on the bus (default on the crane); gamepad = "
                        "a Linux joystick standing in for it (--joystick, default /dev/input/js0); "
                        "script = the mode's scripted operator (default on the bench)")
    p.add_argument("--joystick", metavar="DEVICE",
                   help="Linux joystick device for --operator gamepad (e.g. /dev/input/js0)")
    p.add_argument("--controller", choices=["cranecat", "seed"], default="cranecat",
                   help="cranecat (improved) or seed (the PLC's logic) controller")
    p.add_argument("--period-ms", type=float, default=10.0, help="cycle period (default 10 ms, like the seed PLC)")
    p.add_argument("--watchdog-ms", type=float, default=50.0,
                   help="process-data watchdog of the slaves (default 50 ms)")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds (default: the scenario's length)")
    p.add_argument("--config", type=Path, metavar="TOML",
                   help="controller config TOML (default: the packaged one for --controller), as in `cranecat sim`")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="write SCENARIO_CONTROLLER.csv, SCENARIO_CONTROLLER_summary.json (with the bus figures) "
                        "and the plots here, named as `cranecat sim` names them")
    p.add_argument("--max-bus-errors", type=int, default=DEFAULT_MAX_BUS_ERRORS, metavar="N",
                   help=f"exit 3 (bus fault) when more than N cycles had a wrong working counter "
                        f"(default {DEFAULT_MAX_BUS_ERRORS})")
    p.add_argument("--rt-priority", type=int, default=0, metavar="PRIO",
                   help="run the master at SCHED_FIFO priority PRIO (1..99, needs root); 0 = normal (default)")
    p.add_argument("--netns", metavar="NAME", help=argparse.SUPPRESS)  # master socket in a namespace (demo/tests)
    add_station_arguments(p, "OUT/run_MODE_CONTROLLER.mcap, OUT = --out or out/run")
    p.set_defaults(func=run)


def progress_printer(label: str):
    """Live progress on a terminal; one line at the end otherwise (logs stay readable)."""
    live = sys.stderr.isatty()

    def show(now: float, total: float) -> None:
        done = now >= total - 1e-9
        if live:
            sys.stderr.write(f"\r{label}: {now:6.1f} / {total:.1f} s" + ("\n" if done else ""))
        elif done:
            sys.stderr.write(f"{label}: {total:.1f} s done\n")
        sys.stderr.flush()
    return show


def validate(args: argparse.Namespace) -> None:
    """Every argument and path of `run` (and `demo`), before anything opens or runs."""
    if not 0.2 <= args.period_ms <= 1000:
        raise CliError(f"--period-ms {args.period_ms:g} outside 0.2 .. 1000", 2)
    if not 0 <= args.rt_priority <= 99:
        raise CliError("--rt-priority must be 0 (off) or 1..99", 2)
    if getattr(args, "watchdog_ms", None) is not None and args.watchdog_ms < 3 * args.period_ms:
        raise CliError(f"--watchdog-ms must be at least 3 periods ({3 * args.period_ms:g} ms)", 2)
    if args.max_bus_errors < 0:
        raise CliError(f"--max-bus-errors must be 0 or more, got {args.max_bus_errors}", 2)
    positive_seconds(args.duration)
    if getattr(args, "config", None) is not None:
        input_file(args.config, "controller config")
    if getattr(args, "joystick", None) is not None and not Path(args.joystick).exists():
        raise CliError(f"joystick device {args.joystick} does not exist", 1)
    if args.out is not None:
        output_dir(args.out)
    if getattr(args, "operator", None) == "box" and getattr(args, "segment", "crane") == "bench":
        raise CliError("--operator box needs --segment crane (the bench has no control box)", 2)


def report(result, transport: str, max_bus_errors: int) -> int:
    """The summary in the shared layout; BusFault (exit 3) over the bus-error threshold."""
    print_summary(result.summary, transport=transport, basis="measured tool point", bus=result.bus,
                  events=result.events, files=result.files)
    check_bus_faults(result.bus, max_bus_errors)
    return 0


def run(args: argparse.Namespace) -> int:
    validate(args)
    from cranecat.session.bus_session import run_session

    # EtherCatError and friends are CranecatErrors with their own exit codes (main() prints
    # them): no interface 1, segment mismatch / no OP 3, bad config 2.
    from cranecat.hmi.station import operator_station, record_path

    recording = record_path(args, (args.out or Path("out/run")) / f"run_{args.mode}_{args.controller}.mcap")
    with operator_station(args, recording, f"run on {args.iface}") as hooks:
        result = run_session(
            args.iface, mode=args.mode, heave=args.heave, period_s=args.period_ms / 1000.0,
            controller=args.controller, config_file=args.config, duration_s=args.duration,
            watchdog_ms=args.watchdog_ms, joystick=args.joystick, netns=args.netns, out_dir=args.out,
            rt_priority=args.rt_priority, segment=args.segment,
            operator=args.operator or ("gamepad" if args.joystick else None),
            progress=progress_printer(f"{args.mode}{' + heave' if args.heave else ''} on {args.iface}"),
            hooks=hooks,
        )
    return report(result, f"EtherCAT on {args.iface}", args.max_bus_errors)
