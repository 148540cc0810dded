"""Serial connection to a slave's diag port: auto-detect, reconnect, wrong-baud probing.

Works with real ports, pty paths and pyserial URLs (loop://, socket://, ...).
"""
from __future__ import annotations

from cranecat.errors import DeviceIOError
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterable

import serial
from serial.tools import list_ports

from .monitor import Monitor
from .protocol import DEFAULT_BAUD, format_request

# (vid, pid or None for any, label), in order of preference.
KNOWN_USB = (
    (0x2341, None, "Arduino"),        # Arduino LLC (Uno 0x0043, Mega 2560 0x0042/0x0010, ...)
    (0x2A03, None, "Arduino"),        # Arduino SRL (arduino.org boards)
    (0x1A86, 0x7523, "CH340"),        # common clone USB-serial
    (0x0403, None, "FTDI"),           # FT232 boards and adapters
)
PROBE_BAUDS = (115200, 9600, 57600, 38400, 19200, 230400)


class DiagLinkError(DeviceIOError):
    """Problem the user must fix (no port found, port cannot be opened)."""


@dataclass(frozen=True)
class PortCandidate:
    device: str
    label: str
    vid: int
    pid: int
    serial_number: str | None
    description: str

    def __str__(self) -> str:
        sn = f" sn={self.serial_number}" if self.serial_number else ""
        return f"{self.device} ({self.label} {self.vid:04X}:{self.pid:04X}{sn}, {self.description})"


def find_ports(comports: Callable[[], Iterable] = list_ports.comports) -> list[PortCandidate]:
    """Serial ports of Arduino / CH340 / FTDI USB devices, best match first."""
    found: list[tuple[int, PortCandidate]] = []
    for p in comports():
        vid, pid = getattr(p, "vid", None), getattr(p, "pid", None)
        if vid is None:
            continue
        for rank, (kvid, kpid, label) in enumerate(KNOWN_USB):
            if vid == kvid and (kpid is None or pid == kpid):
                found.append((rank, PortCandidate(p.device, label, vid, pid or 0,
                                                  getattr(p, "serial_number", None),
                                                  getattr(p, "description", "") or "")))
                break
    found.sort(key=lambda rp: (rp[0], rp[1].device))
    return [c for _, c in found]


def open_port(url: str, baud: int, timeout: float = 0.05):
    """Open a port path or pyserial URL without blocking writes."""
    return serial.serial_for_url(url, baudrate=baud, timeout=timeout, write_timeout=0.2)


class SerialLink:
    """A diag port that reconnects by itself.

    read() never raises for I/O trouble: the link goes to 'disconnected', calls
    on_state, and the next read() tries to reopen (every retry_s). With no explicit
    port the USB ports are re-scanned on every attempt (a replugged board may get a new
    /dev/ttyACM* name); the same serial number is preferred.
    """

    def __init__(self, port: str | None, baud: int = DEFAULT_BAUD, *,
                 opener: Callable = open_port, finder: Callable[[], list[PortCandidate]] = find_ports,
                 retry_s: float = 0.5, on_state: Callable[[str, str], None] | None = None,
                 on_connect: Callable[["SerialLink"], None] | None = None,
                 clock: Callable[[], float] = time.monotonic):
        self.port = port
        self.baud = baud
        self.opener = opener
        self.finder = finder
        self.retry_s = retry_s
        self.on_state = on_state
        self.on_connect = on_connect
        self.clock = clock
        self.ser: Any = None              # the open serial.Serial (or a test double)
        self.device: str | None = port
        self.state = "disconnected"
        self.detail = ""
        self.connects = 0
        self.disconnects = 0
        self._serial_number: str | None = None
        self._next_try = 0.0

    # ------------------------------------------------------------------ state
    def _set(self, state: str, detail: str) -> None:
        self.state, self.detail = state, detail
        if self.on_state:
            self.on_state(state, detail)

    def _pick(self) -> str | None:
        if self.port is not None:
            return self.port
        cands = self.finder()
        if not cands:
            return None
        for c in cands:
            if self._serial_number and c.serial_number == self._serial_number:
                return c.device
        self._serial_number = cands[0].serial_number
        return cands[0].device

    def connect(self) -> bool:
        """One attempt; True when the port is open."""
        if self.ser is not None:
            return True
        dev = self._pick()
        if dev is None:
            self.detail = "no Arduino / CH340 / FTDI port found"
            return False
        try:
            self.ser = self.opener(dev, self.baud)
        except (serial.SerialException, OSError, ValueError) as exc:
            self.detail = f"{dev}: {exc}"
            self.ser = None
            return False
        self.device = dev
        self.connects += 1
        self._set("connected", f"{dev} @ {self.baud}")
        if self.on_connect:
            self.on_connect(self)
        return True

    def disconnect(self, reason: str = "closed") -> None:
        if self.ser is not None:
            try:
                self.ser.close()
            except (serial.SerialException, OSError):
                pass
            self.ser = None
            self.disconnects += 1
            self._set("disconnected", reason)
        self._next_try = self.clock() + self.retry_s

    close = disconnect

    # ------------------------------------------------------------------ I/O
    def read(self) -> bytes:
        """Whatever arrived (b"" on timeout / while disconnected). Never raises on I/O errors."""
        if self.ser is None:
            if self.clock() < self._next_try:
                time.sleep(min(0.05, max(0.0, self._next_try - self.clock())))
                return b""
            if not self.connect():
                self._next_try = self.clock() + self.retry_s
                time.sleep(0.02)
                return b""
        ser = self.ser
        if ser is None:
            return b""
        try:
            n = ser.in_waiting
            return ser.read(n if n > 0 else 1)
        except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
            # pyserial raises TypeError/AttributeError from a port closed under its feet.
            self.disconnect(f"read failed: {exc}")
            return b""

    def write(self, data: bytes) -> bool:
        if self.ser is None:
            return False
        try:
            self.ser.write(data)
            return True
        except (serial.SerialException, OSError) as exc:
            self.disconnect(f"write failed: {exc}")
            return False

    def request(self, command: str) -> bool:
        """Send a read-only request ("ID", "STATUS", "RATE=20")."""
        return self.write(format_request(command, with_checksum=True))


def probe_baud(open_at: Callable[[int], Any], bauds: Iterable[int] = PROBE_BAUDS,
               listen_s: float = 1.5, clock: Callable[[], float] = time.monotonic
               ) -> tuple[int, str] | None:
    """Find the baud rate at which the port makes sense.

    open_at(baud) returns an open port (read/write/close). At each rate the probe asks
    for identity and listens. Returns (baud, "diag") for valid diag lines, (baud, "seed")
    for the seed sketches' output, None when nothing fits.
    """
    seed: tuple[int, str] | None = None
    for baud in bauds:
        try:
            port = open_at(baud)
        except (serial.SerialException, OSError, ValueError):
            continue
        mon = Monitor()
        try:
            try:
                port.write(format_request("ID", with_checksum=True))
            except (serial.SerialException, OSError):
                pass
            end = clock() + listen_s
            while clock() < end:
                try:
                    data = port.read(256)
                except (serial.SerialException, OSError):
                    break
                if data:
                    mon.feed(data)
                if mon.counters.lines > 0:
                    return baud, "diag"
            if mon.seed_firmware and seed is None:
                seed = (baud, "seed")
        finally:
            try:
                port.close()
            except (serial.SerialException, OSError):
                pass
    return seed
