"""A fake slave for the diag tests: writes lines into the master side of a pty and
answers the read-only requests, like the firmware's DiagChannel would."""
from __future__ import annotations

import os
import pty
import threading
import time
import tty
from pathlib import Path

from cranecat.diag.protocol import format_line, parse_line

GOLDEN = Path(__file__).resolve().parent / "golden"


def golden_lines(device: str) -> list[bytes]:
    data = (GOLDEN / f"{device}.txt").read_bytes()
    return [l + b"\n" for l in data.split(b"\n") if l]


class PtyPair:
    """A pty whose slave side is reachable under a stable symlink (like /dev/serial/by-id),
    so a test can 'unplug' (close the master) and 'replug' (new pty, same link)."""

    def __init__(self, link_path: Path):
        self.link_path = Path(link_path)
        self.master = -1
        self.slave = -1
        self.plug()

    def plug(self) -> None:
        self.master, self.slave = pty.openpty()
        tty.setraw(self.master)
        tty.setraw(self.slave)
        name = os.ttyname(self.slave)
        tmp = self.link_path.with_suffix(".tmp")
        if tmp.is_symlink():
            tmp.unlink()
        tmp.symlink_to(name)
        os.replace(tmp, self.link_path)
        # The slave fd stays open here (as a kernel would keep the device) so that bytes
        # written before the tool opens the path are kept; the tool opens it by path.

    def unplug(self) -> None:
        if self.master >= 0:
            os.close(self.master)
            self.master = -1
        if self.slave >= 0:
            os.close(self.slave)
            self.slave = -1
        if self.link_path.is_symlink():
            self.link_path.unlink()

    @property
    def path(self) -> str:
        return str(self.link_path)


class FakeSlave(threading.Thread):
    """Writes `script` (list of raw byte chunks) once, then fresh VAL/STA lines every
    `interval` s (continuing seq and ms), and answers ?ID / ?STATUS / ?RATE=."""

    def __init__(self, pair: PtyPair, device: str = "input_slave", script: list[bytes] | None = None,
                 interval: float = 0.02, follow_up: bool = True, repeat_script: bool = False):
        super().__init__(daemon=True)
        self.pair = pair
        self.device = device
        self.script = golden_lines(device) if script is None else list(script)
        self.interval = interval
        self.follow_up = follow_up
        self.repeat_script = repeat_script
        self.stop_event = threading.Event()
        self.requests: list[bytes] = []
        self.paused = threading.Event()
        lines = [parse_line(l) for l in golden_lines(device)]
        self.id_fields = next(l for l in lines if l.tag == "ID").fields
        self.val_fields = [l for l in lines if l.tag == "VAL"][-1].fields
        self.sta_fields = [l for l in lines if l.tag == "STA"][-1].fields
        self.esc_fields = [l for l in lines if l.tag == "ESC"][-1].fields
        self.evt_fields = [l for l in lines if l.tag == "EVT"][0].fields
        last = lines[-1]
        self.seq, self.ms = last.seq + 1, last.ms + 10
        self.counter = 0
        self._rx = b""

    def _write(self, data: bytes) -> bool:
        fd = self.pair.master
        if fd < 0:
            return False
        try:
            os.write(fd, data)
            return True
        except OSError:
            return False

    def line(self, tag: str, fields) -> bytes:
        raw = format_line(tag, self.seq, self.ms, fields)
        self.seq = (self.seq + 1) & 0xFFFF
        return raw

    def _serve_requests(self) -> None:
        fd = self.pair.master
        if fd < 0:
            return
        import select

        while True:
            r, _, _ = select.select([fd], [], [], 0)
            if not r:
                return
            try:
                chunk = os.read(fd, 256)
            except OSError:
                return
            if not chunk:
                return
            self._rx += chunk
            while b"\n" in self._rx:
                req, self._rx = self._rx.split(b"\n", 1)
                req = req.strip(b"\r")
                self.requests.append(req)
                body = req.split(b"*")[0].upper()
                if body == b"?ID":
                    self._write(self.line("ID", self.id_fields))
                elif body == b"?STATUS":
                    self._write(self.line("STA", self.sta_fields))
                elif body.startswith(b"?RATE="):
                    self._write(self.line("RSP", {"req": "rate", "res": "ok",
                                                  "rate": body[6:].decode()}))

    def run(self) -> None:
        while True:
            for chunk in self.script:
                if self.stop_event.is_set():
                    return
                self._write(chunk)
                time.sleep(0.001 if not self.repeat_script else self.interval)
            if not self.repeat_script or not self.script:
                break
        while not self.stop_event.is_set() and self.follow_up:
            if not self.paused.is_set():
                self._serve_requests()
                self.counter += 1
                self.ms += int(self.interval * 1000)
                fields = dict(self.val_fields)
                if "sample_counter" in fields:
                    fields["sample_counter"] = str(int(fields["sample_counter"]) + self.counter)
                self._write(self.line("VAL", fields))
                if self.counter % 25 == 0:
                    self._write(self.line("STA", self.sta_fields))
                    self._write(self.line("ESC", self.esc_fields))
                # The event repeats: a reader that starts late (loaded machine, baud
                # probe) must still get one.
                if self.counter % 50 == 10:
                    self._write(self.line("EVT", self.evt_fields))
            time.sleep(self.interval)

    def stop(self) -> None:
        self.stop_event.set()
        self.join(timeout=5)
