"""Run-time control of a running emulator over a UNIX stream socket: one command line in,
one reply line out ("ok ..." / "error ...").

    unplug N | pull N | plug N [reset] | drop-replies N | status | restart-apps
    device-fault KEY DEVICE absent|nack on|off     (firmware apps: an I2C device of slave KEY)
    box [SIGNAL VALUE] | sdo KEY                   (the crane's control box)
"""
from __future__ import annotations

import socket
import sys
from typing import Callable

from typing import TYPE_CHECKING

from . import al as al_mod

if TYPE_CHECKING:
    from .build import EmulatedSegment


def execute(emulated: "EmulatedSegment", line: str, after_restart: Callable[[], None] | None = None) -> str:
    """One control command -> one reply line."""
    segment = emulated.segment
    words = line.split()
    if not words:
        return "error empty command"
    verb, args = words[0].lower(), words[1:]
    try:
        if verb == "unplug" and len(args) == 1:
            segment.unplug(int(args[0]))
            return f"ok unplugged {int(args[0])}"
        if verb == "pull" and len(args) == 1:
            segment.pull(int(args[0]))
            return f"ok pulled {int(args[0])}"
        if verb == "plug" and len(args) in (1, 2) and (len(args) == 1 or args[1] == "reset"):
            segment.plug(int(args[0]), reset=len(args) == 2)
            return f"ok plugged {int(args[0])}{' reset' if len(args) == 2 else ''}"
        if verb == "drop-replies" and len(args) == 1 and int(args[0]) >= 0:
            segment.drop_replies = int(args[0])
            return f"ok dropping the next {segment.drop_replies} replies"
        if verb == "restart-apps" and not args:
            emulated.restart_applications()
            if after_restart is not None:
                after_restart()
            return "ok applications restarted"
        if verb == "box" and len(args) in (0, 2):
            if emulated.box is None:
                return "error no control box in this segment (--segment bench)"
            if args:
                emulated.box.set(args[0], args[1])
            return "ok box " + emulated.box.summary()
        if verb == "sdo" and len(args) == 1:
            app = emulated.applications.get(args[0])
            sdo, mailbox = getattr(app, "sdo", None), getattr(app, "mailbox", None)
            if sdo is None or mailbox is None:
                return f"error {args[0]!r} has no CoE mailbox"
            return f"ok {args[0]} {sdo.counters.summary()} mbx_received={mailbox.counters.received}"
        if verb == "device-fault" and len(args) == 4 and args[3] in ("on", "off"):
            app = emulated.applications.get(args[0])
            inject = getattr(app, "device_fault", None)
            if inject is None:
                return f"error slave {args[0]!r} runs no firmware with devices"
            inject(args[1], args[2], args[3] == "on")
            return f"ok device-fault {' '.join(args)}"
        if verb == "status" and not args:
            segment.refresh(segment.clock())
            stats = segment.stats
            counters = (f"frames={stats.frames} retransmissions={stats.retransmissions}"
                        f" lost_replies={stats.lost_replies} dropped={stats.dropped}"
                        f" max_service_us={stats.max_service_us:.0f} max_stall_us={stats.max_stall_us:.0f}")
            return "ok " + " | ".join([counters] + [describe(emulated, n) for n in range(len(segment.slaves))])
    except ValueError as exc:
        return f"error {exc}"
    return (f"error unknown command {line.strip()!r} (unplug N, pull N, plug N [reset], drop-replies N, status,"
            " restart-apps, device-fault KEY DEVICE absent|nack on|off, box [SIGNAL VALUE], sdo KEY)")


def describe(emulated: "EmulatedSegment", position: int) -> str:
    segment = emulated.segment
    esc = segment.slaves[position]
    linked = (segment.break_before is None or position < segment.break_before) and position not in segment.pulled
    state = esc.al.al
    text = (f"pos={position} key={esc.key} state=0x{state.status_byte:02x}"
            f"({al_mod.STATE_NAMES.get(state.state, '?')}) alcode=0x{state.code:04x}"
            f" station=0x{esc.station_address:04x} linked={int(linked)}"
            f" watchdog_ok={int(esc.watchdog.status_ok)}")
    app_summary = getattr(emulated.applications.get(esc.key), "summary", None)
    return f"{text} {app_summary()}" if app_summary is not None else text


def send_command(path: str, command: str, timeout_s: float = 2.0) -> str:
    """Send one command to the emulator's control socket; returns the reply line."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
        sock.settimeout(timeout_s)
        sock.connect(path)
        sock.sendall(command.strip().encode() + b"\n")
        reply = b""
        while not reply.endswith(b"\n"):
            chunk = sock.recv(4096)
            if not chunk:
                break
            reply += chunk
    return reply.decode().strip()


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) < 2:
        print("usage: python -m cranecat.emu.control SOCKET COMMAND...", file=sys.stderr)
        return 2
    reply = send_command(argv[0], " ".join(argv[1:]))
    print(reply)
    return 0 if reply.startswith("ok") else 1


if __name__ == "__main__":
    sys.exit(main())
