"""The emulator process: raw socket on one interface, frame loop, application steps,
control socket and signals.

Single-threaded on purpose: frames, applications and control commands are serialised, so
the ESC model needs no locks and a frame always sees a consistent process image.
"""
from __future__ import annotations

from cranecat.errors import DeviceIOError
import gc
import os
import selectors
import signal
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from . import control
from .apps import PdiPort
from .build import EmulatedSegment
from .frame import ETHERTYPE_ECAT

class ControlSocketError(DeviceIOError, OSError):
    """The --control socket could not be created."""


PACKET_OUTGOING = 4          # sll_pkttype of frames this host sent (our own replies)
MAX_FRAME = 1518 + 4


@dataclass
class ServerOptions:
    iface: str
    control_path: str | None = None
    ready_file: str | None = None
    app_period_s: float = 0.001
    eeprom_flush_s: float = 0.5
    verbose: bool = False
    realtime_priority: int = 20       # SCHED_FIFO priority; 0 = leave the scheduler alone


class EmulatorServer:
    def __init__(self, emulated: EmulatedSegment, options: ServerOptions):
        self.emu = emulated
        self.segment = emulated.segment
        self.options = options
        self.ports = {esc.key: PdiPort(esc) for esc in self.segment.slaves}
        self._stop = False
        self._app_epoch_s = time.monotonic()     # the firmware counts time from its power-on
        self._pending_signals: list[int] = []
        self.selector = selectors.DefaultSelector()

    # ---------------------------------------------------------------- setup ----------
    def open_socket(self) -> socket.socket:
        sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETHERTYPE_ECAT))
        sock.bind((self.options.iface, ETHERTYPE_ECAT))
        sock.setblocking(False)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        return sock

    def open_control(self) -> socket.socket | None:
        path = self.options.control_path
        if not path:
            return None
        try:
            if os.path.exists(path):
                os.unlink(path)
            listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            listener.bind(path)
        except OSError as exc:
            raise ControlSocketError(f"cannot create control socket {path}: {exc}") from exc
        listener.listen(4)
        listener.setblocking(False)
        return listener

    def _install_signals(self) -> socket.socket:
        wake_r, wake_w = socket.socketpair()
        wake_r.setblocking(False)
        wake_w.setblocking(False)
        signal.set_wakeup_fd(wake_w.fileno(), warn_on_full_buffer=False)
        for signum in (signal.SIGTERM, signal.SIGINT, signal.SIGUSR1, signal.SIGUSR2):
            signal.signal(signum, lambda n, _frame: self._pending_signals.append(n))
        self._wake_w = wake_w
        return wake_r

    def _raise_priority(self) -> None:
        """Answer within the master's 2 ms receive timeout even on a loaded machine: a
        SCHED_FIFO emulator preempts ordinary processes. The loop sleeps in select(), and
        the kernel's RT throttling keeps a runaway from freezing the host."""
        priority = self.options.realtime_priority
        if priority <= 0 or not hasattr(os, "sched_setscheduler"):
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except (PermissionError, OSError) as exc:
            print(f"cranecat-emu: running without real-time priority ({exc})", file=sys.stderr)

    def _announce_ready(self) -> None:
        line = f"cranecat-emu ready iface={self.options.iface} slaves={len(self.segment.slaves)} pid={os.getpid()}"
        print(line, flush=True)
        if self.options.ready_file:
            tmp = Path(self.options.ready_file + ".tmp")
            tmp.write_text(f"ready {self.options.iface} {len(self.segment.slaves)} {os.getpid()}\n")
            tmp.replace(self.options.ready_file)

    # ---------------------------------------------------------------- loop -----------
    def run(self) -> int:
        listener = self.open_control()         # first: a bad path fails before touching the NIC
        try:
            sock = self.open_socket()
        except OSError:
            self._close_control(listener)
            raise
        wake = self._install_signals()
        self.selector.register(sock, selectors.EVENT_READ, "frames")
        self.selector.register(wake, selectors.EVENT_READ, "signals")
        if listener is not None:
            self.selector.register(listener, selectors.EVENT_READ, "control")
        try:
            self._prepare()
            self._loop(sock, wake, listener)
        finally:
            self.emu.flush_eeproms()
            sock.close()
            self._close_control(listener)
            if self.options.ready_file and os.path.exists(self.options.ready_file):
                os.unlink(self.options.ready_file)
        stats = self.segment.stats
        print(f"cranecat-emu stopped frames={stats.frames} retransmissions={stats.retransmissions} "
              f"max_service_us={stats.max_service_us:.0f} max_stall_us={stats.max_stall_us:.0f}", flush=True)
        return 0

    def _prepare(self) -> None:
        self._raise_priority()
        self._app_epoch_s = time.monotonic()
        self._step_applications(self._app_epoch_s)   # first step may build lookup tables: before ready
        gc.collect()
        gc.freeze()              # keep collector pauses short while serving frames
        self._announce_ready()

    def _loop(self, sock: socket.socket, wake: socket.socket, listener: socket.socket | None) -> None:
        next_app_s = last_flush_s = time.monotonic()
        stats = self.segment.stats
        while not self._stop:
            timeout = max(0.0, next_app_s - time.monotonic())
            ready = self.selector.select(timeout)
            # Time beyond the planned sleep = time frames may have waited for us.
            stall_us = (time.monotonic() - next_app_s) * 1e6 if not ready else 0.0
            stats.max_stall_us = max(stats.max_stall_us, stall_us)
            for key, _events in ready:
                if key.data == "frames":
                    self._serve_frames(sock)
                elif key.data == "signals":
                    self._drain(wake)
                elif key.data == "control" and listener is not None:
                    self._serve_control(listener)
            self._handle_signals()
            now = time.monotonic()
            if now >= next_app_s:
                self._step_applications(now)
                next_app_s = max(next_app_s + self.options.app_period_s, now)
            if now - last_flush_s >= self.options.eeprom_flush_s:
                self.emu.flush_eeproms()
                last_flush_s = now

    def _close_control(self, listener: socket.socket | None) -> None:
        if listener is None:
            return
        listener.close()
        if self.options.control_path and os.path.exists(self.options.control_path):
            os.unlink(self.options.control_path)

    def _serve_frames(self, sock: socket.socket) -> None:
        stats = self.segment.stats
        while True:
            try:
                data, address = sock.recvfrom(MAX_FRAME)
            except BlockingIOError:
                return
            received_ns = time.perf_counter_ns()
            # Only our own transmissions are skipped: an ESC processes every 0x88A4 frame,
            # whatever its source MAC (a locally administered one already has bit 0x02 set),
            # and only sets SOURCE_MAC_RETURNED on the way back.
            if address[2] == PACKET_OUTGOING or len(data) < 14:
                continue
            reply = self.segment.handle(data)
            if reply is not None:
                try:
                    sock.send(reply)
                except OSError as exc:   # e.g. link went down under us: the master retries
                    print(f"cranecat-emu: send failed: {exc}", file=sys.stderr)
            stats.max_service_us = max(stats.max_service_us, (time.perf_counter_ns() - received_ns) / 1000)
            if self.options.verbose:
                self._log_frame(data, reply)

    def _after_restart(self) -> None:
        """After `restart-apps`: the rebooted firmware counts time from now."""
        self._app_epoch_s = time.monotonic()
        self._step_applications(self._app_epoch_s)

    def _step_applications(self, now_s: float) -> None:
        self.segment.refresh(now_s)        # the firmware must see a watchdog that expired
        firmware_s = now_s - self._app_epoch_s
        for key, app in self.emu.applications.items():
            app.step(self.ports[key], firmware_s)

    def _serve_control(self, listener: socket.socket) -> None:
        try:
            conn, _ = listener.accept()
        except BlockingIOError:
            return
        with conn:
            conn.settimeout(1.0)
            request = b""
            try:
                while not request.endswith(b"\n") and len(request) < 4096:
                    chunk = conn.recv(4096)
                    if not chunk:
                        break
                    request += chunk
                reply = control.execute(self.emu, request.decode(errors="replace"), self._after_restart)
                conn.sendall(reply.encode() + b"\n")
            except OSError:
                return
        if self.options.verbose:
            print(f"cranecat-emu: control {request.decode(errors='replace').strip()!r} -> {reply}", file=sys.stderr)

    @staticmethod
    def _drain(sock: socket.socket) -> None:
        try:
            while sock.recv(512):
                pass
        except BlockingIOError:
            pass

    def _handle_signals(self) -> None:
        while self._pending_signals:
            signum = self._pending_signals.pop(0)
            if signum in (signal.SIGTERM, signal.SIGINT):
                self._stop = True
            elif signum == signal.SIGUSR1:
                self.segment.unplug(len(self.segment.slaves) - 1)
            elif signum == signal.SIGUSR2:
                self.segment.plug(len(self.segment.slaves) - 1)

    def _log_frame(self, request: bytes, reply: bytes | None) -> None:
        from .frame import parse_reply
        try:
            for command, index, address, data, wkc in parse_reply(reply or request):
                print(f"cranecat-emu: idx={index:3d} cmd={command:2d} adr=0x{address:08x} "
                      f"len={len(data)} wkc={wkc}", file=sys.stderr)
        except ValueError as exc:
            print(f"cranecat-emu: unparsable frame: {exc}", file=sys.stderr)
