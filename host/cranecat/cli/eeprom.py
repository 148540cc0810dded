"""`cranecat eeprom read|write|verify --iface IF --slave N [FILE]`: a slave's SII EEPROM via SOEM;
`cranecat eeprom decode|dump FILE | --iface IF --slave N`: what an image contains.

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
            a.add_argument("--bytes", type=int, default=None, dest="nbytes",
                           help="bytes to read: even, at most the EEPROM's size (default: all of it)")
        if action == "write":
            a.add_argument("--force", action="store_true",
                           help="write an image whose identity differs from the YAML, or one shorter "
                                "than the EEPROM")
            a.add_argument("--full", action="store_true", help="write every word, not only those that differ")
        if action == "verify":
            a.add_argument("--force", action="store_true",
                           help="compare an image shorter than the EEPROM (only its bytes; never 'verify ok')")
        a.set_defaults(func=run)
    _register_inspect(actions)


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


def device_eeprom_bytes(image: bytes | None = None) -> int:
    """Size of the slave's EEPROM: the YAML's `eeprom_bytes` (every cranecat device), else the
    size word of the image's SII header when it is plausible, else 4 KiB (LAN9252 boards)."""
    from cranecat.ethercat import eeprom as sii

    try:
        from cranecat import REPO_ROOT
        from cranecat.esi.spec import load_segment

        return int(load_segment(REPO_ROOT / "esi" / "slaves.yaml").eeprom_bytes)
    except Exception:  # no YAML beside an installed package: fall back to the image / default
        pass
    if image is not None and len(image) >= 0x80:
        size = (int.from_bytes(image[0x7C:0x7E], "little") + 1) * 128
        if 128 <= size <= 65536:
            return size
    return sii.SII_BYTES


def check_image_size(image: bytes, eeprom_bytes: int, action: str, force: bool) -> list[str]:
    """Refusals (CliError) and warnings for an image of this size, before any bus traffic."""
    from cranecat.esi import sii as layout

    n = len(image)
    if n < layout.CATEGORIES_START + 2:
        raise CliError(f"image of {n} bytes is shorter than the SII header ({layout.CATEGORIES_START + 2} bytes)", 2)
    if n % 2:
        raise CliError(f"image of {n} bytes: the EEPROM holds 16-bit words, the size must be even", 2)
    if n > eeprom_bytes:
        raise CliError(f"image of {n} bytes does not fit the slave's EEPROM of {eeprom_bytes} bytes", 2)
    if n < eeprom_bytes:
        what = f"image of {n} bytes is shorter than the EEPROM ({eeprom_bytes} bytes)"
        if not force:
            hint = "--force writes it anyway" if action == "write" else "--force compares only its bytes"
            raise CliError(f"{what}: the rest would be left unchecked ({hint})", 2)
        return [f"{what}: bytes {n}..{eeprom_bytes - 1} are not {'written or ' if action == 'write' else ''}checked"]
    return []


def _save(path: Path, data: bytes) -> None:
    """Atomically: a temporary file beside the target, renamed when complete."""
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        tmp.write_bytes(data)
        tmp.replace(path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise CliError(f"cannot save to {path}: {exc.strerror}", 1) from None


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
    partial: list[str] = []
    if args.action in ("write", "verify"):
        path = args.file
        if path is None:
            if expected is None:
                raise CliError(f"slave {args.slave} is not in esi/slaves.yaml; give an image FILE", 2)
            path = sii.default_image_path(expected)
        if path.is_dir():
            raise CliError(f"{path} is a directory, not an image", 2)
        try:
            image = path.read_bytes()
        except OSError as exc:
            raise CliError(f"cannot read image {path}: {exc.strerror}", 1 if path.exists() else 2) from None
        eeprom_bytes = device_eeprom_bytes(image)
        partial = check_image_size(image, eeprom_bytes, args.action, getattr(args, "force", False))
        try:
            ident = sii.image_identity(image)
        except EtherCatError as exc:
            raise CliError(f"image {path}: {exc}", 2) from None
        print(f"image {path}: {ident.describe()}")
        if args.action == "write":
            problems = (sii.image_problems(image, expected, eeprom_bytes) if expected is not None
                        else [f"slave {args.slave} is not in esi/slaves.yaml"])
            if problems and not args.force:
                raise CliError("refusing to write this image (--force writes it anyway): " + "; ".join(problems), 2)
            for line in problems:
                print(f"warning (--force): {line}")
        for line in partial:
            print(f"warning (--force): {line}")
    else:
        eeprom_bytes = device_eeprom_bytes()
        if args.nbytes is None:
            args.nbytes = eeprom_bytes
        if not 2 <= args.nbytes <= eeprom_bytes or args.nbytes % 2:
            raise CliError(f"--bytes {args.nbytes}: give an even count from 2 to the EEPROM's "
                           f"{eeprom_bytes} bytes", 2)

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
            try:
                print(sii.image_identity(data).describe())
            except EtherCatError as exc:
                print(f"no SII identity in the first {len(data)} bytes ({exc})")
            if args.file:
                _save(args.file, data)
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
        if partial:
            print(f"partial: the first {len(image)} of {eeprom_bytes} bytes are identical; the rest was not checked")
        else:
            print(f"verify ok: {len(image)} bytes identical")
        if args.action == "write":
            print("power-cycle the slave (or re-scan) so the ESC and the master load the new SII")
        return 0
    except EtherCatError as exc:
        raise CliError(str(exc).replace("\n", " "), 1) from None
    finally:
        bus.close()


# ---- decode / dump: an image file or a live slave's EEPROM, shown ------------------------

def _register_inspect(actions) -> None:
    texts = {
        "decode": "show the SII fields: header with CRC check, strings, General, FMMU, SyncM, "
                  "TxPDO/RxPDO, DC",
        "dump": "hex dump of the SII with word addresses",
    }
    for action, text in texts.items():
        a = actions.add_parser(action, help=text, description=text + ". Give an image FILE, or "
                               "--iface and --slave to read the slave's EEPROM (through its end marker).")
        a.add_argument("file", nargs="?", type=Path, help="SII image (e.g. esi/generated/CRANECAT_INPUT.bin)")
        a.add_argument("--iface", help="network interface of the EtherCAT segment (instead of FILE)")
        a.add_argument("--slave", type=int, metavar="N", help="slave position, 1 = first after the master")
        if action == "decode":
            a.add_argument("--json", action="store_true", help="print the decoded fields as JSON")
        else:
            a.add_argument("--bytes", type=int, dest="nbytes", default=None,
                           help="bytes to show (default: the file, or a live EEPROM through its end marker)")
        a.set_defaults(func=run_inspect)


def _image_for_inspect(args: argparse.Namespace) -> tuple[bytes, str]:
    from cranecat.errors import DeviceIOError, InputError

    if (args.file is None) == (args.iface is None):
        raise InputError(f"eeprom {args.action}: give either an image FILE or --iface IF --slave N")
    if args.file is not None:
        try:
            return args.file.read_bytes(), str(args.file)
        except OSError as exc:
            raise DeviceIOError(f"cannot read image {args.file}: {exc.strerror}") from None
    if args.slave is None:
        raise InputError(f"eeprom {args.action} --iface needs --slave N")
    from cranecat.ethercat import eeprom as sii_io
    from cranecat.ethercat.bus import open_bus
    from cranecat.ethercat.siiscan import read_to_end
    from cranecat.ethercat.slaveinfo import read_errors

    bus = open_bus("pysoem", args.iface)
    bus.open()                  # InterfaceError (exit 1) goes to main()
    try:
        found = bus.scan()      # NoSlavesError (exit 3) goes to main()
        if not 1 <= args.slave <= len(found):
            raise DeviceIOError(f"no slave {args.slave} on {args.iface}: {len(found)} slave(s) found")
        slave = bus.slave(args.slave - 1)
        nbytes = getattr(args, "nbytes", None)
        try:
            data = sii_io.read_sii(slave, nbytes) if nbytes else read_to_end(slave)
        except read_errors() as exc:
            raise DeviceIOError(f"reading the SII of slave {args.slave} on {args.iface} failed: {exc}") from None
        return data, f"slave {args.slave} ({found[args.slave - 1].name}) on {args.iface}"
    finally:
        bus.close()


def run_inspect(args: argparse.Namespace) -> int:
    import json

    from cranecat.errors import InputError
    from cranecat.esi import sii, sii_report

    image, source = _image_for_inspect(args)
    if args.action == "dump":
        if args.nbytes:
            image = image[:args.nbytes]
        print(f"{source}: {len(image)} bytes")
        print(sii_report.hexdump(image))
        return 0
    try:
        rep = sii_report.report(image)
    except sii.SiiError as exc:
        raise InputError(f"{source} is not a valid SII image: {exc}") from None
    if args.json:
        print(json.dumps({"source": source, **rep}, indent=2))
    else:
        print(f"{source}:")
        print(sii_report.render(rep))
    return 0 if rep["header"]["crc"]["ok"] else 1
