"""`cranecat eeprom read|write|verify --iface IF --slave N [FILE]`: a slave's SII EEPROM via SOEM.

Replaces Easy Configurator's EEPROM step. `write` takes the generated image for the slave's
YAML device by default, refuses an image whose identity does not match the YAML (unless
--force), writes only the words that differ, then verifies by reading everything back.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cranecat.cli.main import CliError
from cranecat.cli.paths import output_file


def register(subparsers, summary: str) -> None:
    p = subparsers.add_parser("eeprom", help=summary, description=summary + ".")
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    helps = {
        "read": ("read the EEPROM", "where to save the image (default: print its identity only)"),
        "write": ("write an image, then verify it", "image (default: esi/generated/<YAML name of slave N>.bin)"),
        "verify": ("compare the EEPROM with an image", "image (default: esi/generated/<YAML name of slave N>.bin)"),
    }
    for action, (text, file_help) in helps.items():
        a = actions.add_parser(action, help=text, description=text + ".")
        a.add_argument("file", nargs="?", type=Path, help=file_help)
        a.add_argument("--iface", required=True, help="network interface of the EtherCAT segment")
        a.add_argument("--slave", required=True, type=int, metavar="N",
                       help="slave position, 1 = first after the master (SOEM numbering)")
        a.add_argument("--quiet", action="store_true", help="no progress bar")
        if action == "read":
            a.add_argument("--bytes", type=int, default=4096, dest="nbytes", help="bytes to read (default 4096)")
        if action == "write":
            a.add_argument("--force", action="store_true",
                           help="write an image whose identity differs from the YAML")
            a.add_argument("--full", action="store_true", help="write every word, not only those that differ")
        a.set_defaults(func=run)


class _ProgressBar:
    """A live bar on a terminal; in a log (stderr not a terminal) one line when done, no '\\r'."""

    def __init__(self, label: str, enabled: bool):
        self.label = label
        self.enabled = enabled
        self.live = sys.stderr.isatty()

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        if not self.live:
            if done >= total:
                sys.stderr.write(f"{self.label}: {done}/{total} B\n")
                sys.stderr.flush()
            return
        width = 30
        filled = width * done // max(total, 1)
        sys.stderr.write(f"\r{self.label:<8} [{'#' * filled}{'.' * (width - filled)}] {done}/{total} B")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _expected_for(position: int):
    from cranecat.ethercat import expected_segment

    for exp in expected_segment():
        if exp.position == position:
            return exp
    return None


def run(args: argparse.Namespace) -> int:
    from cranecat.ethercat import EtherCatError
    from cranecat.ethercat import eeprom as sii
    from cranecat.ethercat.bus import open_bus

    if args.slave < 1:
        raise CliError(f"--slave must be 1 or more (1 = first slave after the master), got {args.slave}")
    if args.action == "read" and args.file is not None:
        output_file(args.file, "image file")
    position = args.slave - 1
    expected = _expected_for(position)
    image = None
    if args.action in ("write", "verify"):
        path = args.file
        if path is None:
            if expected is None:
                raise CliError(f"slave {args.slave} is not in esi/slaves.yaml; give an image FILE", 2)
            path = sii.default_image_path(expected)
        try:
            image = path.read_bytes()
        except OSError as exc:
            raise CliError(f"cannot read image {path}: {exc.strerror}", 2) from None
        ident = sii.image_identity(image)
        print(f"image {path}: {ident.describe()}")
        if args.action == "write":
            problems = (sii.image_problems(image, expected) if expected is not None
                        else [f"slave {args.slave} is not in esi/slaves.yaml"])
            if problems and not getattr(args, "force", False):
                raise CliError("refusing to write this image (use --force to write it anyway):\n  "
                               + "\n  ".join(problems), 1)
            for line in problems:
                print(f"warning (--force): {line}")

    bus = open_bus("pysoem", args.iface)
    try:
        bus.open()
        found = bus.scan()
        if not 0 <= position < len(found):
            raise CliError(f"no slave {args.slave} on {args.iface}: {len(found)} slave(s) found", 1)
        slave = bus.slave(position)
        print(f"slave {args.slave}: {found[position].name or '(no name)'}")
        show = not args.quiet
        if args.action == "read":
            data = sii.read_sii(slave, args.nbytes, _ProgressBar("read", show))
            print(sii.image_identity(data).describe())
            if args.file:
                args.file.write_bytes(data)
                print(f"saved {len(data)} bytes to {args.file}")
            return 0
        assert image is not None          # write and verify loaded it above
        if args.action == "write":
            current = (None if getattr(args, "full", False)
                       else sii.read_sii(slave, len(image), _ProgressBar("compare", show)))
            count = sii.write_sii(slave, image, _ProgressBar("write", show), current=current)
            print(f"wrote {count} word(s)")
        diffs = sii.verify_sii(slave, image, _ProgressBar("verify", show))
        if diffs:
            shown = ", ".join(f"0x{w:04X}" for w in diffs[:8]) + (" ..." if len(diffs) > 8 else "")
            print(f"verify FAILED: {len(diffs)} word(s) differ ({shown})")
            return 1
        print(f"verify ok: {len(image)} bytes identical")
        if args.action == "write":
            print("power-cycle the slave (or re-scan) so the ESC and the master load the new SII")
        return 0
    except EtherCatError as exc:
        raise CliError(str(exc), 1) from None
    finally:
        bus.close()
