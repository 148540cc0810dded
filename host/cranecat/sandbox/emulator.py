"""Start and stop `cranecat emu` (E1's emulated segment) inside a veth namespace."""
from __future__ import annotations

from cranecat.errors import DeviceIOError
import contextlib
import os
import selectors
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

from cranecat.emu.control import send_command

from cranecat.netns import VethSegment, veth_segment

READY_PREFIX = "cranecat-emu ready"


class EmulatorError(DeviceIOError, RuntimeError):
    """The emulator did not start or its control socket failed."""


@dataclass
class EmulatorProcess:
    segment: VethSegment
    process: subprocess.Popen
    control_path: str
    stderr_path: str
    extra_args: list[str] = field(default_factory=list)

    @property
    def iface(self) -> str:
        """The interface the master opens."""
        return self.segment.master_iface

    def command(self, line: str, timeout_s: float = 5.0) -> str:
        """Send one control command ('unplug 1', 'status', ...); returns the reply line."""
        text = send_command(self.control_path, line, timeout_s)
        if not text.startswith("ok"):
            raise EmulatorError(f"emulator refused {line!r}: {text}")
        return text

    def status(self) -> list[dict[str, str]]:
        """'status' reply parsed into one dict per slave (key=value fields)."""
        text = self.command("status")
        slaves: list[dict[str, str]] = []
        for token in text.split()[1:]:
            if "=" not in token:
                continue
            key, value = token.split("=", 1)
            if key == "pos":
                slaves.append({})
            if slaves:
                slaves[-1][key] = value
        return slaves

    def stderr_tail(self, lines: int = 20) -> str:
        try:
            with open(self.stderr_path, encoding="utf-8", errors="replace") as fh:
                return "".join(fh.readlines()[-lines:])
        except OSError:
            return ""


def _wait_ready(proc: subprocess.Popen, timeout_s: float) -> str:
    assert proc.stdout is not None        # started with stdout=PIPE
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout_s
    buffered = ""
    try:
        while time.monotonic() < deadline:
            if proc.poll() is not None:
                raise EmulatorError(f"emulator exited with code {proc.returncode} before it was ready")
            if not sel.select(timeout=0.1):
                continue
            chunk = os.read(proc.stdout.fileno(), 4096).decode(errors="replace")
            if not chunk:
                continue
            buffered += chunk
            for line in buffered.splitlines():
                if line.startswith(READY_PREFIX):
                    return line
        raise EmulatorError(f"emulator not ready within {timeout_s:g} s")
    finally:
        sel.close()


def _stop(proc: subprocess.Popen, timeout_s: float = 5.0) -> None:
    if proc.poll() is not None:
        return
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout_s)


@contextlib.contextmanager
def running_emulator(segment: VethSegment, extra_args: Sequence[str] = (),
                     ready_timeout_s: float = 20.0, workdir: str | None = None) -> Iterator[EmulatorProcess]:
    """`python -m cranecat.emu` on the segment's emulator end, in its namespace."""
    tmp = workdir or tempfile.mkdtemp(prefix="cranecat-emu-")
    control = os.path.join(tmp, "control.sock")
    stderr_path = os.path.join(tmp, "emu.stderr")
    if "--segment" not in extra_args:
        extra_args = ["--segment", "bench", *extra_args]     # the emulator's default is the crane
    argv = [*segment.exec_prefix(), sys.executable, "-u", "-m", "cranecat.emu",
            "--iface", segment.emulator_iface, "--control", control, *extra_args]
    with open(stderr_path, "wb") as err:
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=err, stdin=subprocess.DEVNULL)
    emu = EmulatorProcess(segment, proc, control, stderr_path, list(extra_args))
    try:
        try:
            _wait_ready(proc, ready_timeout_s)
        except EmulatorError as exc:
            raise EmulatorError(f"{exc}; emulator stderr:\n{emu.stderr_tail()}") from None
        yield emu
    finally:
        _stop(proc)
        if proc.stdout:
            proc.stdout.close()


@contextlib.contextmanager
def emulated_segment(extra_args: Sequence[str] = (), prefix: str = "cc") -> Iterator[EmulatorProcess]:
    """Namespace + veth + emulator; all removed on exit."""
    with veth_segment(prefix) as segment, running_emulator(segment, extra_args) as emu:
        yield emu
