"""`cranecat` entry point.

Each sub-command lives in its own module under cranecat.cli and exposes
`register(subparsers)`; it sets `func` on its parser. The function returns an exit code.
Errors meant for the user are raised as CliError and printed without a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from cranecat.errors import CranecatError

# (module, one-line summary) — modules are imported lazily so a broken optional
# dependency of one command does not take the whole CLI down.
COMMANDS = [
    ("gen", "generate ESI XML, SII images, C header and Python layout from the PDO YAML"),
    ("sim", "run the crane control loop against the simulated plant"),
    ("emu", "run the emulated EtherCAT slave segment on a network interface"),
    ("scan", "list the slaves on an EtherCAT interface and compare with the YAML"),
    ("eeprom", "read / write / verify a slave's SII EEPROM"),
    ("run", "run the control loop on a real (or emulated) EtherCAT segment"),
    ("diag", "live diagnostics of a slave over its USB serial port"),
    ("demo", "hardware-free crane session: emulated segment + real master + plant"),
    ("log", "summary, CSV and plots of a recorded run (MCAP)"),
]


class CliError(Exception):
    """A user-facing error: message printed as 'cranecat: error: ...', exit code `code`."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cranecat",
        description="cranecat — EtherCAT crane slaves: generator, simulator, master, diagnostics.",
    )
    from cranecat import __version__

    parser.add_argument("--version", action="version", version=f"cranecat {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, summary in COMMANDS:
        try:
            mod = importlib.import_module(f"cranecat.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"cranecat.cli.{name}":
                continue  # command not built yet
            raise
        mod.register(sub, summary)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except CliError as exc:
        print(f"cranecat: error: {exc}", file=sys.stderr)
        return exc.code
    except CranecatError as exc:
        print(f"cranecat: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("cranecat: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
