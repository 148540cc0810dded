"""`cranecat demo`: the whole stack without hardware.

A private network namespace with a veth pair, the emulated two-slave segment on one end
(separate process), the real SOEM master on the other, the control loop closed through the
crane plant on the heave scenario; plots and a summary are written and their place printed.
Without the rights to create a namespace it says so and runs the in-process simulation.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from cranecat.cli.main import CliError
from cranecat.cli.summary import DEFAULT_MAX_BUS_ERRORS, print_summary
from cranecat.emu.cli_args import FIRMWARE_BACKENDS
from cranecat.hmi.station import add_arguments as add_station_arguments

DEFAULT_OUT = Path("out/demo")
SCENARIO = "heave"


def register(subparsers, summary: str) -> None:
    p = subparsers.add_parser("demo", help=summary, description=summary + ".")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="DIR",
                   help=f"where plots, log and summary go (default {DEFAULT_OUT})")
    p.add_argument("--duration", type=float, metavar="S", help="shorten the scenario to S seconds")
    p.add_argument("--period-ms", type=float, default=10.0, help="master cycle period (default 10 ms)")
    p.add_argument("--controller", choices=["cranecat", "seed"], default="cranecat")
    p.add_argument("--sim", action="store_true", help="skip the EtherCAT stack: in-process simulation only")
    p.add_argument("--firmware", choices=list(FIRMWARE_BACKENDS), default="native",
                   help="how the slaves' firmware runs: native = its code built for the host "
                        "(`python -m cranecat.emu.firmware_lib` builds it); simavr = the .elf images in "
                        "simavr (`python -m cranecat.emu.firmware_simavr` builds them; --sim stays native)")
    p.add_argument("--rt-priority", type=int, default=40, metavar="PRIO",
                   help="SCHED_FIFO priority of master (PRIO) and emulator (PRIO-1), default 40; 0 = normal")
    p.add_argument("--max-bus-errors", type=int, default=DEFAULT_MAX_BUS_ERRORS, metavar="N",
                   help=f"exit 3 (bus fault) when more than N cycles had a wrong working counter "
                        f"(default {DEFAULT_MAX_BUS_ERRORS})")
    add_station_arguments(p, "OUT/heave_CONTROLLER.mcap")
    p.set_defaults(func=run)


def _emulator_args(controller: str, firmware: str = "native") -> list[str]:
    """The emulated plant gets the scenario's tilt waves and the controller's input firmware."""
    return ["--scenario", SCENARIO, "--controller", controller, "--firmware", firmware]


def run_simulation(args: argparse.Namespace, why: str) -> int:
    from cranecat.session.bus_session import write_files
    from cranecat.sim.runner import simulate

    from .run import progress_printer

    print(f"cranecat demo: {why}; running the in-process simulation (cranecat sim) instead.")
    with _station(args) as hooks:
        result = simulate(SCENARIO, args.controller, dt=args.period_ms / 1000.0, duration_s=args.duration,
                          progress=progress_printer("simulation"), hooks=hooks, realtime=args.hmi)
    files = write_files(result.log, result.scenario,
                        {**result.summary, "transport": "in-process simulation"}, args.out)
    print_summary(result.summary, transport="in-process simulation", basis="true tool point", files=files)
    return 0


def _station(args: argparse.Namespace):
    from cranecat.hmi.station import operator_station, record_path

    return operator_station(args, record_path(args, args.out / f"{SCENARIO}_{args.controller}.mcap"), "demo")


def run(args: argparse.Namespace) -> int:
    from .run import validate

    validate(args)
    from cranecat.emu.firmware_slaves import load
    from cranecat.netns import namespace_support
    from cranecat.sim.runner import FIRMWARE_FILTER

    load(args.firmware, FIRMWARE_FILTER[args.controller])   # missing or stale: one line, the command

    if args.sim:
        return run_simulation(args, "--sim given")
    reason = namespace_support()
    if reason:
        return run_simulation(args, f"cannot create a network namespace ({reason})")

    from cranecat.ethercat import EtherCatError
    from cranecat.sandbox.emulator import EmulatorError, emulated_segment
    from cranecat.netns import NamespaceError
    from cranecat.session.bus_session import run_session

    from cranecat.realtime import set_fifo

    from .run import progress_printer, report

    period_s = args.period_ms / 1000.0
    try:
        with emulated_segment(_emulator_args(args.controller, args.firmware)) as emu:
            if args.rt_priority:
                # Cycle timing matters more than the rest of the machine for this session.
                try:
                    set_fifo(emu.process.pid, max(1, args.rt_priority - 1))
                except PermissionError:
                    print("cranecat demo: no SCHED_FIFO for the emulator (permission); normal scheduling")
            print(f"cranecat demo: namespace {emu.segment.namespace}, emulator pid {emu.process.pid} on "
                  f"{emu.segment.emulator_iface}, SOEM master on {emu.iface}, period {args.period_ms:g} ms")
            for key, path in emu.diag_ports.items():
                print(f"cranecat demo: {key} firmware diag on {path} (cranecat diag --port {path})")
            with _station(args) as hooks:
                result = run_session(emu.iface, mode="auto", heave=True, period_s=period_s,
                                     controller=args.controller, duration_s=args.duration,
                                     netns=emu.segment.namespace, out_dir=args.out, rt_priority=args.rt_priority,
                                     progress=progress_printer("heave scenario over EtherCAT"), hooks=hooks)
    except NamespaceError as exc:
        return run_simulation(args, f"cannot create a network namespace ({exc})")
    except (EmulatorError, EtherCatError) as exc:
        raise CliError(f"EtherCAT demo failed: {exc}", exc.exit_code) from None
    print(f"cranecat demo: {len(result.log)} cycles of '{result.scenario.name}' through the real master")
    return report(result, "EtherCAT, emulated segment", args.max_bus_errors)
