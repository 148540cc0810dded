"""`cranecat gen`: PDO YAML -> ESI XML, SII images, firmware header, host layout."""
from __future__ import annotations

import argparse
import os
from pathlib import Path

from cranecat import DEFAULT_SEGMENT_YAML, DEFAULT_YAML, REPO_ROOT

HELP = """\
Generate every artefact of the PDO contract from one YAML file:
  ESI XML (esi/generated/cranecat.xml), SII EEPROM images (esi/generated/<NAME>.bin),
  the firmware header (firmware/lib/pdo/cranecat_pdo.h) and the host layout
  (host/cranecat/pdo/generated_layout.py); from the crane's bus (esi/segment.yaml,
  validated against the PDO YAML) the layout of every position
  (host/cranecat/pdo/generated_segment.py) and SII images of the third-party devices
  for the emulator (esi/generated/EK1818.bin, EL3255.bin).

With no options it reads esi/slaves.yaml and writes those default places. Files whose
contents are unchanged are left alone (reported as "unchanged").
--out DIR writes all outputs flat into DIR instead. --check writes nothing and exits 1
naming every stale or missing file (CI runs this). Bad input exits 2 with file:line
and nothing is written.

Examples:
  cranecat gen
  cranecat gen --check
  cranecat gen --yaml esi/profiles/uiademocrane.yaml --out /tmp/legacy
"""


def register(subparsers, summary: str = "") -> None:
    p = subparsers.add_parser("gen", help=summary, description=HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--yaml", type=Path, default=None, metavar="FILE",
                   help=f"PDO contract YAML (default: {os.path.relpath(DEFAULT_YAML, REPO_ROOT)})")
    p.add_argument("--segment", type=Path, default=None, metavar="FILE",
                   help=f"bus description (default: {os.path.relpath(DEFAULT_SEGMENT_YAML, REPO_ROOT)} "
                        "with the default --yaml; none with another --yaml)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="write every output flat into DIR instead of the default places")
    p.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 and name every file that is stale or missing")
    p.set_defaults(func=run)


def _show(path: Path) -> str:
    """Path as the user would type it: relative below the working directory, else absolute."""
    path = path.resolve()
    try:
        return str(path.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def run(args) -> int:
    from cranecat.cli.main import CliError
    from cranecat.esi import generate
    from cranecat.esi.spec import load_segment
    from cranecat.esi.yamlsrc import SpecError

    from cranecat.cli.paths import input_file, output_dir

    yaml_path = args.yaml if args.yaml is not None else DEFAULT_YAML
    input_file(yaml_path, "PDO YAML")
    if args.out is not None and not args.check:
        output_dir(args.out)
    if args.yaml is not None and args.out is None and args.yaml.resolve() != DEFAULT_YAML.resolve():
        raise CliError(f"--yaml {args.yaml} needs --out DIR: the default places hold the "
                       f"outputs of {os.path.relpath(DEFAULT_YAML, REPO_ROOT)} (firmware header, host layout)")
    bus_path = args.segment
    if bus_path is None and args.yaml is None:
        bus_path = DEFAULT_SEGMENT_YAML
    try:
        segment = load_segment(yaml_path)
        bus = None
        if bus_path is not None:
            from cranecat.esi.segment_spec import load_bus
            bus = load_bus(bus_path, segment)
        outputs = generate.plan(segment, yaml_path, args.out, bus=bus, bus_path=bus_path)
    except SpecError as exc:
        raise CliError(str(exc), 2) from None

    if args.check:
        stale = [o for o in outputs if not generate.is_current(o)]
        for o in stale:
            print(f"stale: {_show(o.path)}")
        if stale:
            print(f"{len(stale)} of {len(outputs)} generated files are stale; run `cranecat gen`")
            return 1
        print(f"all {len(outputs)} generated files are up to date")
        return 0

    for o in outputs:
        if generate.is_current(o):
            print(f"unchanged {_show(o.path)}")
            continue
        try:
            generate.write_atomic(o.path, o.data)
        except OSError as exc:
            raise CliError(f"cannot write {o.path}: {exc.strerror or exc}", 1) from None
        print(f"wrote     {_show(o.path)} ({len(o.data)} bytes)")
    return 0
