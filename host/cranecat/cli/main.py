"""`cranecat` entry point.

Each sub-command lives in its own module under cranecat.cli and exposes
`register(subparsers)`; it sets `func` on its parser. The function returns an exit code.
Every error meant for the user is a cranecat.errors.CranecatError: main() prints it as one
line on stderr and exits with its `exit_code` (table in cranecat/errors.py and docs/cli.md).
"""
from __future__ import annotations

import argparse
import importlib
import sys

from cranecat.errors import EXIT_INTERRUPTED, EXIT_IO, CranecatError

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


class CliError(CranecatError):
    """A user-facing error raised by a command module, with its exit code (default 2: usage)."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.exit_code = code


def one_line(message: str) -> str:
    """An error message as a single line (multi-line details joined with '; ')."""
    parts = [part.strip() for part in str(message).splitlines() if part.strip()]
    return "; ".join(parts) or "unknown error"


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
    except CranecatError as exc:
        print(f"cranecat: error: {one_line(str(exc))}", file=sys.stderr)
        return exc.exit_code
    except OSError as exc:
        # A file, port or interface the command could not use: an I/O error, not a bug.
        where = f" {exc.filename}" if exc.filename else ""
        print(f"cranecat: error:{where} {exc.strerror or exc}", file=sys.stderr)
        return EXIT_IO
    except KeyboardInterrupt:
        print("cranecat: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
