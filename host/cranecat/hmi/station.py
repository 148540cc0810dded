"""The operator station of one run: the recorder and (with --hmi) the web page, as the loop's hooks.

    with operator_station(args, record_path, label) as hooks:
        run_loop(..., hooks=hooks)

The context ends the recording with the reason the loop stopped (finished, interrupted,
fault) and shuts the web server down; the CLI commands add the options with add_arguments().
"""
from __future__ import annotations

import argparse
import contextlib
import ipaddress
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path

from cranecat.errors import InputError
from cranecat.record.observer import LoopHooks, Observer, stop_reason

DEFAULT_PORT = 8642
TOKEN_ENV = "CRANECAT_HMI_TOKEN"


def add_arguments(p: argparse.ArgumentParser, default_record: str) -> None:
    """--record / --no-record and the --hmi options, shared by run, demo and sim."""
    g = p.add_argument_group("recording (MCAP)")
    g.add_argument("--record", type=Path, metavar="PATH",
                   help=f"write the run to this MCAP file (default {default_record}); "
                        "read it with `cranecat log` or Foxglove")
    g.add_argument("--no-record", action="store_true", help="do not record the run")
    h = p.add_argument_group("operator station (web HMI)")
    h.add_argument("--hmi", action="store_true",
                   help="serve the operator page (switches, lamps, read-outs, live plots) while the loop runs")
    h.add_argument("--hmi-port", type=int, default=DEFAULT_PORT, metavar="PORT",
                   help=f"port of the page (default {DEFAULT_PORT}; 0 = any free port)")
    h.add_argument("--hmi-bind", default="127.0.0.1", metavar="ADDR",
                   help="address to listen on (default 127.0.0.1); any other address needs "
                        f"--hmi-allow-remote and a token (--hmi-token or ${TOKEN_ENV})")
    h.add_argument("--hmi-allow-remote", action="store_true",
                   help="allow a non-loopback --hmi-bind (the page then asks for the token)")
    h.add_argument("--hmi-token", metavar="TOKEN", help=f"token the page must present (default ${TOKEN_ENV})")
    h.add_argument("--hmi-hold", action="store_true",
                   help="keep serving the page after the loop ends, until Ctrl-C")


def record_path(args: argparse.Namespace, default: Path) -> Path | None:
    if args.no_record:
        if args.record is not None:
            raise InputError("--record and --no-record exclude each other")
        return None
    return args.record if args.record is not None else default


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def hmi_settings(args: argparse.Namespace) -> dict | None:
    """Checked --hmi options (host, port, token) or None without --hmi."""
    if not args.hmi:
        return None
    token = args.hmi_token or os.environ.get(TOKEN_ENV) or None
    if not 0 <= args.hmi_port <= 65535:
        raise InputError(f"--hmi-port {args.hmi_port} outside 0..65535")
    if not _is_loopback(args.hmi_bind):
        if not args.hmi_allow_remote:
            raise InputError(f"--hmi-bind {args.hmi_bind} is not a loopback address: "
                             "add --hmi-allow-remote (and a token) to serve the page on the network")
        if not token or len(token) < 12:
            raise InputError(f"a non-loopback --hmi-bind needs a token of at least 12 characters "
                             f"(--hmi-token or ${TOKEN_ENV})")
    return {"host": args.hmi_bind, "port": args.hmi_port, "token": token}


@contextlib.contextmanager
def operator_station(args: argparse.Namespace, record: Path | None, label: str = "") -> Iterator[LoopHooks]:
    """Recorder + HMI for one run; yields the hooks to hand to run_loop (None-free)."""
    from cranecat.record.writer import Recorder

    settings = hmi_settings(args)
    observers: list[Observer] = []
    recorder = None
    if record is not None:
        recorder = Recorder(record, metadata={"label": label})
        observers.append(recorder)
    board = server = None
    if settings is not None:
        from .commands import SwitchBoard
        from .server import HmiServer

        board = SwitchBoard()
        server = HmiServer(board, **settings)
        server.start()
        observers.append(server)
        print(f"cranecat: operator station at {server.url}", file=sys.stderr, flush=True)
    hooks = LoopHooks(observers, board)
    # Short GIL slices: the writer and web threads hand the GIL back to the loop within 0.5 ms.
    switch = sys.getswitchinterval()
    sys.setswitchinterval(min(switch, 0.0005))
    try:
        yield hooks
    except BaseException as exc:
        hooks.stop(stop_reason(exc))
        raise
    else:
        hooks.stop("finished")
    finally:
        sys.setswitchinterval(switch)
        if server is not None:
            try:
                if getattr(args, "hmi_hold", False):
                    print(f"cranecat: loop ended; the page stays at {server.url} until Ctrl-C",
                          file=sys.stderr, flush=True)
                    while True:
                        time.sleep(3600)
                else:
                    server.flush_stopped()     # the pages get "loop stopped" before the socket closes
            except KeyboardInterrupt:
                pass
            finally:
                server.close()
        if recorder is not None and hooks.stopped is not None and recorder.cycles_written:
            print(f"recorded {recorder.cycles_written} cycles to {recorder.path}", file=sys.stderr)
