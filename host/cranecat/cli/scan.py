"""`cranecat scan --iface IF`: the slaves on a segment, compared with the crane's bus
(esi/segment.yaml) or, with --segment bench, the two-slave bench (esi/slaves.yaml)."""
from __future__ import annotations

import argparse

from cranecat.errors import EXIT_BUS


def register(subparsers, summary: str) -> None:
    p = subparsers.add_parser("scan", help=summary, description=summary + ".")
    p.add_argument("--iface", required=True, help="network interface of the EtherCAT segment (e.g. eth0)")
    p.add_argument("--no-map", action="store_true",
                   help="only enumerate (config_init); skip PDO mapping, which takes the slaves to SAFEOP")
    p.add_argument("--no-sii", action="store_true", help="skip reading the SII category summary")
    p.add_argument("--segment", choices=("crane", "bench"), default="crane",
                   help="crane (default): compare with every position of esi/segment.yaml (control box "
                        "first); bench: only our two slaves of esi/slaves.yaml")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import struct

    import pysoem

    from cranecat.esi.sii import SiiError
    from cranecat.ethercat import EtherCatError, describe_al_status, expected_segment, state_name
    from cranecat.ethercat.bus import open_bus
    from cranecat.ethercat.segment import bench_hint, identity_problems, size_problems, source_of
    from cranecat.ethercat.siiscan import read_summary

    expected = expected_segment(args.segment)
    source = source_of(expected)
    bus = open_bus("pysoem", args.iface, expected=expected)
    bus.open()              # InterfaceError (exit 1) goes to main()
    try:
        found = bus.scan()      # NoSlavesError (exit 3)
        print(f"{len(found)} slave(s) on {args.iface}:")
        summaries = {}
        if not args.no_sii:
            for s in found:
                try:
                    summaries[s.position] = read_summary(bus.slave(s.position)).describe()
                except (EtherCatError, SiiError, pysoem.EepromError, pysoem.WkcError, struct.error) as exc:
                    # a broken SII is a finding, not a crash
                    summaries[s.position] = f"SII unreadable: {exc}"
        problems = identity_problems(expected, found)
        if not args.no_map and not problems:
            try:
                found = bus.map_pdos()
            except (EtherCatError, pysoem.ConfigMapError, pysoem.WkcError) as exc:
                problems.append(f"PDO mapping failed: {exc}")
            problems += size_problems(expected, found)
        for s in found:
            exp = next((e for e in expected if e.position == s.position), None)
            print(f"  slave {s.soem_index}: {s.name or '(no name)'}")
            print(f"    identity  vendor 0x{s.vendor_id:08X}  product 0x{s.product_code:08X}  "
                  f"revision 0x{s.revision:08X}")
            print(f"    state     {state_name(s.state)}  AL status {describe_al_status(s.al_status)}")
            if s.input_bytes is not None:
                print(f"    mapped    inputs {s.input_bytes} B, outputs {s.output_bytes} B")
            if s.position in summaries:
                print(f"    SII       {summaries[s.position]}")
            if exp is not None:
                print(f"    YAML      {exp.key} = {exp.name} (inputs {exp.input_bytes} B, "
                      f"outputs {exp.output_bytes} B)")
            else:
                print(f"    YAML      not in {source}")
        if problems:
            print(f"MISMATCH against {source}:")
            for line in problems:
                print(f"  - {line}")
            hint = bench_hint(expected, found)
            if hint:
                print(hint)
            return EXIT_BUS
        print(f"segment matches {source}")
        return 0
    finally:
        bus.close()
