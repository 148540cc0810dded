"""Argument parsing and start-up shared by `cranecat emu` and `python -m cranecat.emu`."""
from __future__ import annotations

from cranecat.errors import EXIT_INPUT, EXIT_IO, CranecatError
import argparse
from pathlib import Path


# Firmware back ends of the plant application: the firmware's code built for the host, or
# the real .elf images in simavr (cranecat.emu.firmware_slaves).
FIRMWARE_BACKENDS = ("native", "simavr")


class EmuStartError(CranecatError):
    """Start-up problem meant for the user (bad interface, missing image, ...)."""

    def __init__(self, message: str, exit_code: int = EXIT_IO):
        super().__init__(message)
        self.exit_code = exit_code


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--iface", required=True, help="network interface to serve (AF_PACKET, EtherType 0x88A4)")
    parser.add_argument("--segment", choices=("crane", "bench"), default="crane",
                        help="crane (default): the bus of esi/segment.yaml, Beckhoff control box (EK1818, "
                             "EL3255 with CoE) then our two slaves; bench: only our two slaves")
    parser.add_argument("--box-script", type=Path, metavar="FILE",
                        help="drive the emulated control box: lines `T_S SIGNAL VALUE` in firmware seconds "
                             "(left_x 20000, left_x.error 1, auto_selector 1, ...)")
    parser.add_argument("--box-joystick", metavar="DEVICE",
                        help="Linux joystick (/dev/input/jsN) moving the box's sticks (axes 0-3) and buttons (0-3)")
    parser.add_argument("--app", choices=("plant", "loopback"), default="plant",
                        help="application side of the slaves (default plant: the slaves' firmware on the crane "
                             "plant; loopback: echo without firmware)")
    parser.add_argument("--firmware", choices=FIRMWARE_BACKENDS, default="native",
                        help="how the firmware runs: native = its code built for the host "
                             "(python -m cranecat.emu.firmware_lib builds it); simavr = the .elf "
                             "images in simavr, one thread per AVR (python -m cranecat.emu.firmware_simavr "
                             "builds them)")
    parser.add_argument("--al-mode", choices=("emulation", "strict"), default="emulation",
                        help="emulation: ESC device emulation like the EasyCAT; "
                             "strict: full AL state machine with AL codes")
    parser.add_argument("--sii-output", type=Path, help="SII image of the output slave (position 0)")
    parser.add_argument("--sii-input", type=Path, help="SII image of the input slave (position 1)")
    parser.add_argument("--eeprom-dir", type=Path, help="persist EEPROM writes to DIR/<slave key>.bin")
    parser.add_argument("--control", metavar="PATH", help="UNIX socket for run-time commands (unplug/plug/status)")
    parser.add_argument("--ready-file", metavar="PATH", help="file written once frames are being answered")
    parser.add_argument("--app-period-ms", type=float, default=1.0, help="firmware loop period (default 1 ms)")
    parser.add_argument("--rt-priority", type=int, default=20,
                        help="SCHED_FIFO priority of the emulator (default 20; 0 = normal scheduling)")
    parser.add_argument("--seed", type=int, default=0, help="plant random seed")
    parser.add_argument("--plant-params", metavar="TOML", help="plant parameters (default: packaged defaults)")
    parser.add_argument("--scenario", help="give the plant this cranecat.sim scenario's tilt profile and sensor faults")
    parser.add_argument("--controller", default="cranecat", choices=("cranecat", "seed"),
                        help="input firmware variant as in cranecat sim: cranecat = complementary filter, seed = MA-32")
    parser.add_argument("--no-diag-pty", action="store_true",
                        help="do not give the firmware's diag serial ports a pseudo-terminal each "
                             "(default: one per slave, path printed as 'cranecat-emu diag KEY PATH')")
    parser.add_argument("--diag-link-dir", type=Path, metavar="DIR",
                        help="also link DIR/<slave key> to each diag pty (a stable path across restarts)")
    parser.add_argument("-v", "--verbose", action="store_true", help="log every frame to stderr")


def run(args: argparse.Namespace) -> int:
    from .apps import PlantSetup
    from .build import bench_devices, build_segment, crane_devices
    from .server import ControlSocketError, EmulatorServer, ServerOptions

    app = args.app
    if app == "plant":
        from cranecat.sim.runner import FIRMWARE_FILTER

        from .firmware_lib import FirmwareBuildError
        from .firmware_slaves import load
        try:
            load(args.firmware, FIRMWARE_FILTER[args.controller])   # missing or stale: say so now
        except FirmwareBuildError as exc:
            raise EmuStartError(str(exc)) from exc
    if args.eeprom_dir is not None:
        args.eeprom_dir.mkdir(parents=True, exist_ok=True)
    if args.diag_link_dir is not None:
        args.diag_link_dir.mkdir(parents=True, exist_ok=True)
    setup = PlantSetup(seed=args.seed, params_path=args.plant_params, scenario=args.scenario,
                       controller=args.controller, firmware=args.firmware, diag_pty=not args.no_diag_pty,
                       diag_link_dir=str(args.diag_link_dir) if args.diag_link_dir else None)
    sii_paths = {"output_slave": args.sii_output, "input_slave": args.sii_input}
    if (args.box_script is not None or args.box_joystick) and args.segment != "crane":
        raise EmuStartError("--box-script / --box-joystick need the crane segment (the bench has no control box)",
                            EXIT_INPUT)
    try:
        devices = crane_devices(sii_paths) if args.segment == "crane" else bench_devices(sii_paths)
        emulated = build_segment(app=app, strict=args.al_mode == "strict", devices=devices,
                                 eeprom_dir=args.eeprom_dir, plant_setup=setup, box_script=args.box_script,
                                 box_joystick=args.box_joystick)
    except (FileNotFoundError, ValueError) as exc:     # a named image / box script missing or bad: bad input
        raise EmuStartError(str(exc), EXIT_INPUT) from exc
    except OSError as exc:
        raise EmuStartError(str(exc)) from exc
    options = ServerOptions(iface=args.iface, control_path=args.control, ready_file=args.ready_file,
                            app_period_s=args.app_period_ms / 1000.0, verbose=args.verbose,
                            realtime_priority=args.rt_priority)
    server = EmulatorServer(emulated, options)
    try:
        return server.run()
    except ControlSocketError as exc:
        raise EmuStartError(str(exc)) from exc
    except PermissionError as exc:
        raise EmuStartError(f"cannot open a raw socket on {args.iface}: {exc} (needs root / CAP_NET_RAW)") from exc
    except OSError as exc:
        raise EmuStartError(f"cannot serve interface {args.iface!r}: {exc}") from exc
