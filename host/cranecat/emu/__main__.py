"""python -m cranecat.emu --iface IF ... (same as `cranecat emu`)."""
from __future__ import annotations

import argparse
import sys

from .cli_args import EmuStartError, add_arguments, run


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m cranecat.emu",
                                     description="emulated cranecat EtherCAT segment (see cranecat/emu/README.md)")
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except EmuStartError as exc:
        print(f"cranecat-emu: error: {exc}", file=sys.stderr)
        return exc.exit_code


if __name__ == "__main__":
    sys.exit(main())
