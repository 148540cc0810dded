"""`cranecat emu --iface IF`: run the emulated EtherCAT slave segment (cranecat.emu)."""
from __future__ import annotations

import argparse


def register(subparsers, summary: str) -> None:
    from cranecat.emu.cli_args import add_arguments
    parser = subparsers.add_parser("emu", help=summary, description=summary + " (see host/cranecat/emu/README.md)")
    add_arguments(parser)
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from cranecat.emu.cli_args import run

    return run(args)     # EmuStartError is a CranecatError: main() prints it
