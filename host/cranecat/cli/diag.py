"""`cranecat diag`: live diagnostics of a slave over its USB serial port."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from cranecat.cli.main import CliError
from cranecat.cli.paths import output_file, positive_seconds

EPILOG = """\
examples:
  cranecat diag                              live view, port found by USB VID/PID
  cranecat diag --port /dev/ttyACM0 --record run.csv   also writes run.events.jsonl
  cranecat diag --once --json                one snapshot for scripts
  cranecat diag --identify                   board, firmware, git describe, product/revision
Protocol: docs/diag-protocol.md. Requests sent to the slave are read-only.
"""


def register(subparsers, summary: str) -> None:
    p = subparsers.add_parser("diag", help=summary, description=summary, epilog=EPILOG,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--port", help="serial port or pyserial URL (default: auto-detect Arduino/CH340/FTDI)")
    p.add_argument("--baud", type=int, default=115200, help="baud rate (default 115200)")
    p.add_argument("--record", metavar="FILE", help="write VAL lines to FILE (CSV) and events to FILE's .events.jsonl")
    p.add_argument("--once", action="store_true", help="print one snapshot and exit")
    p.add_argument("--json", action="store_true", help="with --once / --identify: JSON on stdout")
    p.add_argument("--identify", action="store_true", help="ask for the identity line, print it and exit")
    p.add_argument("--rate", type=int, metavar="HZ", help="set the slave's VAL rate (0..50 Hz, 0 = off)")
    p.add_argument("--timeout", type=float, default=5.0, help="seconds to wait in --once / --identify (default 5)")
    p.add_argument("--duration", type=float, help="live view: stop after this many seconds")
    p.add_argument("--no-probe", action="store_true", help="do not probe other baud rates when nothing decodes")
    p.set_defaults(func=run)


def _check_args(args) -> None:
    if args.json and not (args.once or args.identify):
        raise CliError("--json needs --once or --identify")
    if args.once and args.identify:
        raise CliError("use either --once or --identify")
    if args.baud <= 0:
        raise CliError(f"--baud must be positive, not {args.baud}")
    if args.rate is not None and not 0 <= args.rate <= 50:
        raise CliError(f"--rate must be 0..50 Hz, not {args.rate}")
    if args.timeout <= 0:
        raise CliError("--timeout must be positive")
    positive_seconds(args.duration)
    if args.record:
        output_file(Path(args.record), "record file")
    # A device path that does not exist fails now, not as a view waiting for it forever
    # (pyserial URLs such as socket:// or loop:// are not paths).
    if args.port is not None and "://" not in args.port and not Path(args.port).exists():
        raise CliError(f"cannot open serial port {args.port}: it does not exist", 1)


def _make_session(args):
    from cranecat.diag.link import SerialLink, find_ports
    from cranecat.diag.recorder import Recorder
    from cranecat.diag.session import DiagSession

    port = args.port
    if port is None:
        cands = find_ports()
        if not cands:
            raise CliError("no Arduino (2341/2A03), CH340 (1A86:7523) or FTDI (0403) serial port "
                           "found; plug the slave in or pass --port", 1)
        if len(cands) > 1:
            print("cranecat diag: several boards found, using the first "
                  "(pass --port to choose): " + "; ".join(map(str, cands)), file=sys.stderr)
    requests = []
    if args.rate is not None:
        requests.append(f"RATE={args.rate}")
    if args.identify:
        requests.append("ID")
    elif args.once:
        requests += ["ID", "STATUS"]
    link = SerialLink(port, args.baud)
    recorder = None
    if args.record:
        try:
            recorder = Recorder(args.record)
        except OSError as exc:
            raise CliError(str(exc), 1) from None
    session = DiagSession(link, recorder=recorder, requests=tuple(requests))
    if not link.connect() and args.port is not None:
        # A port named on the command line must open; an auto-detected one may come back.
        session.close()
        raise CliError(f"cannot open {link.detail}", 1)
    return session


def _no_data_error(session, what: str) -> CliError:
    m = session.monitor
    if m.seed_firmware:
        return CliError("the port carries the seed firmware's unframed output (9600 baud), "
                        "not the cranecat diag protocol: flash the cranecat firmware", 1)
    if m.baud_suspect and not session.probe_done:
        found = session.probe()
        if found is not None:
            baud, kind = found
            if kind == "seed":
                return CliError(f"wrong baud rate: the port sends the seed firmware's output at "
                                f"{baud} baud; flash the cranecat firmware", 1)
            return CliError(f"wrong baud rate: the slave answers at {baud} baud; "
                            f"run with --baud {baud}", 1)
        return CliError(f"{m.counters.bytes} bytes received but nothing decodes at "
                        f"{session.link.baud} baud, nor at the usual rates", 1)
    if session.link.state != "connected" and session.link.connects == 0:
        return CliError(f"cannot open the port: {session.link.detail}", 1)
    return CliError(f"no {what} within the timeout ({m.counters.bytes} bytes received)", 1)


def _identify(args, session) -> int:
    ok = session.wait_for(lambda m: bool(m.identity), args.timeout)
    if not ok:
        raise _no_data_error(session, "ID line")
    ident = session.monitor.identity
    if args.json:
        print(json.dumps({"port": session.link.device, "identity": ident,
                          "warnings": list(session.monitor.warnings)}, indent=2))
    else:
        for k, v in ident.items():
            print(f"{k:8} {v}")
        for w in session.monitor.warnings:
            print(f"warning: {w}", file=sys.stderr)
    return 0


def _once(args, session) -> int:
    # A full snapshot: VAL, STA and ID lines; whatever else came meanwhile is included. If
    # only VAL lines come (e.g. an older firmware), the snapshot is printed at the timeout.
    ok = session.wait_for(lambda m: bool(m.values) and bool(m.stats) and bool(m.identity),
                          args.timeout)
    if not ok and not session.monitor.values:
        raise _no_data_error(session, "VAL line")
    snap = session.monitor.snapshot()
    snap["port"] = session.link.device
    if args.json:
        print(json.dumps(snap, indent=2, default=str))
    else:
        from rich.console import Console

        from cranecat.diag.view import render

        Console().print(render(session.monitor, f"{session.link.device} @ {session.link.baud}", True,
                               live=False))
    return 0


def _live(args, session) -> int:
    from rich.console import Console
    from rich.live import Live

    from cranecat.diag.view import render

    console = Console()
    m = session.monitor
    start = time.monotonic()
    last = 0.0

    def link_text() -> str:
        l = session.link
        if l.state == "connected":
            return f"{l.device} @ {l.baud} baud, connected"
        return f"{l.device or 'no port'} — {l.state}: {l.detail}"

    try:
        with Live(render(m, link_text(), False), console=console, refresh_per_second=4,
                  transient=False) as live:
            while True:
                session.pump()
                now = time.monotonic()
                if (not args.no_probe and not session.probe_done and m.baud_suspect
                        and now - start > 2.0):
                    live.update(render(m, "probing baud rates ...", False))
                    session.probe()
                if now - last >= 0.2:
                    last = now
                    live.update(render(m, link_text(), session.link.state == "connected", now))
                if args.duration is not None and now - start >= args.duration:
                    break
    except KeyboardInterrupt:
        pass
    c = m.counters
    print(f"cranecat diag: {c.lines} lines, {c.lost} lost, {c.bad_checksum} bad checksum, "
          f"{c.truncated} truncated, {c.garbage_bytes} garbage bytes, {c.absurd} absurd values",
          file=sys.stderr)
    if session.recorder is not None:
        print(f"cranecat diag: recorded {session.recorder.rows} rows to {session.recorder.path}, "
              f"{session.recorder.events} events to {session.recorder.events_file}", file=sys.stderr)
    if session.link.connects == 0:
        raise CliError(f"never connected to a slave ({session.link.detail or 'no port'})", 1)
    return 0


def run(args) -> int:
    _check_args(args)
    session = _make_session(args)
    try:
        if args.identify:
            return _identify(args, session)
        if args.once:
            return _once(args, session)
        return _live(args, session)   # handles Ctrl-C itself: a normal way to end the view
    finally:
        session.close()
