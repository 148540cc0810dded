"""`cranecat scan --iface IF`: the slaves on a segment, compared with the crane's bus
(esi/segment.yaml) or, with --segment bench, the two-slave bench (esi/slaves.yaml).

`--map` adds what SOEM's `slaveinfo -map` shows: SM and FMMU set-up, every mapped PDO entry
at its byte.bit offset in the process image, DC support, port links and the ESC error
counters; `--sdo` the CoE object dictionary of slaves with a mailbox; `--json` prints any of
it as one JSON document.
"""
from __future__ import annotations

import argparse
import json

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
    p.add_argument("--map", action="store_true", dest="show_map",
                   help="show SM / FMMU set-up, every mapped PDO entry with its process-image offset, "
                        "DC, port links and ESC error counters (0x0300..0x0313)")
    p.add_argument("--sdo", action="store_true",
                   help="list the CoE object dictionary of slaves that have a mailbox")
    p.add_argument("--json", action="store_true", help="print the scan as one JSON document")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cranecat.errors import InputError
    from cranecat.ethercat import expected_segment
    from cranecat.ethercat.bus import open_bus

    if args.show_map and args.no_map:
        raise InputError("--map and --no-map exclude each other")
    expected = expected_segment(args.segment)
    bus = open_bus("pysoem", args.iface, expected=expected)
    bus.open()              # InterfaceError (exit 1) goes to main()
    try:
        result = collect(bus, args, expected)      # NoSlavesError (exit 3) goes to main()
    finally:
        bus.close()
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print_text(result)
    return EXIT_BUS if result["problems"] else 0


def collect(bus, args: argparse.Namespace, expected) -> dict:
    """Scan the segment; a JSON-ready dict of what was found and how it differs from the YAML."""
    import pysoem

    from cranecat.ethercat.segment import bench_hint, identity_problems, size_problems, source_of
    from cranecat.ethercat.siiscan import read_summary
    from cranecat.ethercat.slaveinfo import mapping_problems, read_errors, read_esc_info, read_sii_info

    found = bus.scan()
    detail = args.show_map or args.sdo
    summaries, infos = {}, {}
    for s in found:
        if not args.no_sii:
            try:
                summaries[s.position] = read_summary(bus.slave(s.position)).describe()
            except read_errors() as exc:  # a broken SII is a finding, not a crash
                summaries[s.position] = f"SII unreadable: {exc}"
        if detail:
            infos[s.position] = read_sii_info(bus.slave(s.position), s.position)
    problems = identity_problems(expected, found)
    mapped = False
    if not args.no_map and not problems:
        try:
            found = bus.map_pdos()
            mapped = True
        except (*read_errors(), pysoem.ConfigMapError) as exc:
            problems.append(f"PDO mapping failed: {exc}")
        problems += size_problems(expected, found)
    by_position = {e.position: e for e in expected}
    slaves = []
    for s in found:
        exp = by_position.get(s.position)
        entry = {
            "position": s.soem_index, "name": s.name,
            "vendor_id": f"0x{s.vendor_id:08X}", "product_code": f"0x{s.product_code:08X}",
            "revision": f"0x{s.revision:08X}", "state": _state(s.state),
            "al_status_code": f"0x{s.al_status:04X}", "al_status": _al(s.al_status),
            "input_bytes": s.input_bytes, "output_bytes": s.output_bytes,
            "sii": summaries.get(s.position),
            "yaml": None if exp is None else {"key": exp.key, "name": exp.name,
                                              "input_bytes": exp.input_bytes, "output_bytes": exp.output_bytes},
        }
        if s.position in infos:
            info, image = infos[s.position]
            if args.show_map:
                read_esc_info(info, bus.slave(s.position), image, mapped=mapped)
            if args.sdo:
                from cranecat.ethercat.slaveinfo import read_od

                read_od(info, bus.slave(s.position))
            entry["detail"] = info.to_json()
            if args.show_map and mapped and exp is not None:
                problems += mapping_problems(f"slave {s.soem_index} ({exp.name})", exp.key, info)
        slaves.append(entry)
    return {"iface": bus.iface, "source": source_of(expected), "slaves": slaves, "mapped": mapped,
            "problems": problems, "matches": not problems,
            "hint": bench_hint(expected, found) if problems else ""}


def _state(code: int) -> str:
    from cranecat.ethercat import state_name

    return state_name(code)


def _al(code: int) -> str:
    from cranecat.ethercat import describe_al_status

    return describe_al_status(code)


def print_text(result: dict) -> None:
    print(f"{len(result['slaves'])} slave(s) on {result['iface']}:")
    for s in result["slaves"]:
        print(f"  slave {s['position']}: {s['name'] or '(no name)'}")
        print(f"    identity  vendor {s['vendor_id']}  product {s['product_code']}  revision {s['revision']}")
        print(f"    state     {s['state']}  AL status {s['al_status']}")
        if s["input_bytes"] is not None:
            print(f"    mapped    inputs {s['input_bytes']} B, outputs {s['output_bytes']} B")
        if s["sii"] is not None:
            print(f"    SII       {s['sii']}")
        y = s["yaml"]
        if y is not None:
            print(f"    YAML      {y['key']} = {y['name']} (inputs {y['input_bytes']} B, "
                  f"outputs {y['output_bytes']} B)")
        else:
            print(f"    YAML      not in {result['source']}")
        if "detail" in s:
            _print_detail(s["detail"])
    if result["problems"]:
        print(f"MISMATCH against {result['source']}:")
        for line in result["problems"]:
            print(f"  - {line}")
        if result["hint"]:
            print(result["hint"])
    else:
        print(f"segment matches {result['source']}")


def _print_detail(d: dict) -> None:
    if d["sync_managers"]:
        print(f"    DC        {'supported' if d['dc_supported'] else 'not supported'}"
              f"{' (64 bit)' if d['dc_64bit'] else ''}")
        ports = [p for p in d["ports"] if p["kind"] != "not implemented"]
        print("    ports     " + "; ".join(
            f"{p['port']} {p['kind']} link {'up' if p['link'] else 'down'}, "
            f"{'closed' if p['loop_closed'] else 'open'}, {'com' if p['communication'] else 'no com'}"
            for p in ports))
        e = d["errors"]
        print(f"    errors    invalid frame {e['invalid_frame']}  rx {e['rx_error']}  "
              f"fwd rx {e['forwarded_rx_error']}  lost link {e['lost_link']}  "
              f"ECAT PU {e['processing_unit']}  PDI {e['pdi']}")
        for sm in d["sync_managers"]:
            if sm["activate"] & 1 or sm["length"]:
                print(f"    SM{sm['index']}       start 0x{sm['start']:04X}  length {sm['length']:3d}  "
                      f"control 0x{sm['control']:02X}  status 0x{sm['status']:02X}  "
                      f"{'enabled' if sm['activate'] & 1 else 'disabled'}  {sm['type']}")
        for f in d["fmmus"]:
            if f["active"]:
                print(f"    FMMU{f['index']}     logical 0x{f['logical_start']:08X}.{f['logical_start_bit']}  "
                      f"length {f['length']:3d}  physical 0x{f['physical_start']:04X}  "
                      f"{f['direction_name']}  "
                      f"{f['usage']}")
    if d["entries"]:
        print("    PDO entries (process image byte.bit, bits):")
        for e in d["entries"]:
            if e["index"] == "0x0000":
                print(f"      {e['direction']:<7} {e['image_offset']:>6}  {'(gap)':<9}  {'':<24} "
                      f"{'':<6} {e['bit_len']:2d}")
            else:
                print(f"      {e['direction']:<7} {e['image_offset']:>6}  {e['index']}:{e['subindex']:02X}  "
                      f"{e['name']:<24} {e['type']:<6} {e['bit_len']:2d}")
    print(f"    mailbox   {d['mailbox']}")
    if d["od"] is not None:
        print(f"    CoE OD    {len(d['od'])} object(s)")
        for o in d["od"]:
            print(f"      0x{o['index']:04X}  {o['name']}")
            for sub in o["subentries"]:
                print(f"        :{sub['subindex']:02X}  {sub['name']:<28} {sub['type']:<6} "
                      f"{sub['bit_len']:3d} bit  access {sub['access']}")
    for v in d["sdo_values"]:
        print(f"    SDO       0x{v['index']:04X}:{v['subindex']:02X}  {v['name']:<30} {v['value']}")
    for note in d["notes"]:
        print(f"    note      {note}")
