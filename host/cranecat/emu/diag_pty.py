"""A pseudo-terminal in place of a slave's USB serial port: `cranecat diag --port PATH` talks to
an emulated slave exactly as to a board.

The bridge moves bytes between a byte source / sink (the emulated firmware's serial TX and
RX) and the master side of a pty. The tool opens the pty's slave side by path, like
/dev/ttyACM0. A pty has no baud rate: whatever the tool sets (115200, 9600) it reads the same
bytes, as it would from a USB CDC port, whose baud setting is ignored too.

It never blocks the emulator: `pump()` reads what the source has, writes what the pty takes
and keeps at most `backlog_bytes` waiting. Nobody reading the port is like nobody listening
on a UART: old bytes are dropped (and counted), so a tool that opens the port later starts
with recent lines, not a stale burst.
"""
from __future__ import annotations

import errno
import os
import pty
import termios
import tty
from collections.abc import Callable
from pathlib import Path

ByteSource = Callable[[], bytes]        # returns the bytes available now (b"" if none)
ByteSink = Callable[[bytes], None]      # takes bytes the tool wrote (requests)

DEFAULT_BACKLOG = 4096
READ_CHUNK = 4096


class DiagPty:
    """One pty bridged to `source` (slave -> tool) and `sink` (tool -> slave)."""

    def __init__(self, source: ByteSource, sink: ByteSink | None = None, *,
                 link: str | Path | None = None, backlog_bytes: int = DEFAULT_BACKLOG):
        self.source = source
        self.sink = sink
        self.backlog_bytes = backlog_bytes
        self.master, self._slave = pty.openpty()
        # Raw both ways (no echo, no CR/LF translation) until the tool sets its own mode; our
        # own slave fd stays open so the master never sees a hang-up between two tool sessions.
        tty.setraw(self.master)
        tty.setraw(self._slave)
        os.set_blocking(self.master, False)
        self.device = os.ttyname(self._slave)
        self.link = Path(link) if link is not None else None
        if self.link is not None:
            tmp = self.link.with_name(self.link.name + ".tmp")
            if tmp.is_symlink() or tmp.exists():
                tmp.unlink()
            tmp.symlink_to(self.device)
            os.replace(tmp, self.link)
        self._pending = bytearray()
        self.bytes_out = 0          # reached the pty
        self.bytes_in = 0           # the tool wrote, handed to the sink
        self.dropped_bytes = 0      # nobody read them in time

    @property
    def path(self) -> str:
        """What to give `cranecat diag --port` (the stable link if there is one)."""
        return str(self.link) if self.link is not None else self.device

    def fileno(self) -> int:
        """The master fd (readable when the tool wrote something), for select()."""
        return self.master

    def pump(self) -> None:
        """Move what is there, both ways, without blocking."""
        if self.master < 0:
            return
        data = self.source()
        if data:
            self._pending += data
        self._write_pending()
        self._read_requests()

    def _write_pending(self) -> None:
        while self._pending:
            try:
                n = os.write(self.master, self._pending)
            except BlockingIOError:
                n = 0
            except OSError as exc:
                if exc.errno != errno.EIO:
                    raise
                n = 0
            if n <= 0:
                break
            self.bytes_out += n
            del self._pending[:n]
        if len(self._pending) > self.backlog_bytes:
            # The pty buffer is full and we are over our own backlog: nobody is reading.
            # Drop what waits in the pty (stale) and the oldest of ours.
            termios.tcflush(self._slave, termios.TCIFLUSH)
            excess = len(self._pending) - self.backlog_bytes
            self.dropped_bytes += excess
            del self._pending[:excess]

    def _read_requests(self) -> None:
        while True:
            try:
                data = os.read(self.master, READ_CHUNK)
            except BlockingIOError:
                return
            except OSError as exc:       # EIO: no tool has the port open
                if exc.errno == errno.EIO:
                    return
                raise
            if not data:
                return
            self.bytes_in += len(data)
            if self.sink is not None:
                self.sink(data)

    def close(self) -> None:
        for fd in (self.master, self._slave):
            if fd >= 0:
                os.close(fd)
        self.master = self._slave = -1
        if self.link is not None and self.link.is_symlink():
            self.link.unlink()

    def __enter__(self) -> DiagPty:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
