"""Faults injected into an emulated segment at process and link level (tests, soak benchmark).

Nothing here touches the slave models: a stall is SIGSTOP/SIGCONT of the emulator process,
a restart is SIGKILL and a fresh `cranecat emu` on the same veth, a flap is the emulator's
veth end set down and up, a drop is the emulator's `drop-replies` control command.

Each fault is a generator of waits (seconds): `run(fault)` sleeps through them; a cyclic
loop calls `step()` of a `FaultRunner` once per cycle instead, so the injection never holds
the interpreter while the cycle should run (a helper thread would: it holds the GIL while
the real-time emulator preempts it).
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence

from cranecat.emu.control import send_command

from cranecat.netns import VethSegment

Fault = Iterator[float]


def _normal_scheduling() -> list[str]:
    """argv prefix that starts a child with normal scheduling: a SCHED_FIFO inherited from the
    master's loop would let the emulator's start-up (imports, tables) compete with the cycle
    at the master's priority; the emulator raises its own priority once it serves frames.
    (A prefix command, not preexec_fn: that would make the master fork instead of vfork.)"""
    chrt = shutil.which("chrt")
    return [chrt, "--other", "0"] if chrt else []


class FaultInjector:
    """Owns the emulator process of one segment (restarts included); `close()` stops it."""

    def __init__(self, segment: VethSegment, extra_args: Sequence[str] = (), rt_priority: int | None = None,
                 ready_timeout_s: float = 30.0):
        self.segment = segment
        # The bench segment (the two cranecat slaves), as running_emulator and the library's
        # expected segment default to; the emulator's own default is the crane's full segment.
        self.extra_args = list(extra_args) if "--segment" in extra_args else ["--segment", "bench", *extra_args]
        self.rt_priority = rt_priority
        self.ready_timeout_s = ready_timeout_s
        self._dir = tempfile.mkdtemp(prefix="cranecat-faults-")
        self.control_path = os.path.join(self._dir, "control.sock")
        self._ready_path = os.path.join(self._dir, "ready")
        self.process: subprocess.Popen | None = None
        self.restarts = 0
        run(self._start())

    @property
    def iface(self) -> str:
        return self.segment.master_iface

    # -- emulator process ---------------------------------------------------------------
    def _spawn(self) -> None:
        if os.path.exists(self._ready_path):
            os.unlink(self._ready_path)
        argv = [*_normal_scheduling(), *self.segment.exec_prefix(), sys.executable, "-m", "cranecat.emu",
                "--iface", self.segment.emulator_iface, "--control", self.control_path,
                "--ready-file", self._ready_path, *self.extra_args]
        err = open(os.path.join(self._dir, f"emu{self.restarts}.stderr"), "wb")
        with err:
            self.process = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=err, stdin=subprocess.DEVNULL)

    def _running(self) -> subprocess.Popen:
        if self.process is None:
            raise RuntimeError("the emulator was stopped (FaultInjector closed)")
        return self.process

    def _start(self) -> Fault:
        """Spawn the emulator, wait (non-blocking) until its ready file appears."""
        self._spawn()
        deadline = time.monotonic() + self.ready_timeout_s
        while not os.path.exists(self._ready_path):
            if self._running().poll() is not None:
                raise RuntimeError(f"emulator exited with code {self._running().returncode} before it was ready")
            if time.monotonic() > deadline:
                raise RuntimeError(f"emulator not ready within {self.ready_timeout_s:g} s")
            yield 0.005
        if self.rt_priority:
            from cranecat.realtime import set_fifo

            set_fifo(self._running().pid, self.rt_priority)

    def command(self, line: str) -> str:
        return send_command(self.control_path, line)

    # -- faults -------------------------------------------------------------------------
    def stall(self, seconds: float) -> Fault:
        """The whole segment stops answering (frames queue up) and then resumes."""
        pid = self._running().pid
        os.kill(pid, signal.SIGSTOP)
        try:
            yield seconds
        finally:
            os.kill(pid, signal.SIGCONT)

    def kill_restart(self, gap_s: float = 0.1) -> Fault:
        """Power loss of every slave: SIGKILL, then a fresh emulator (INIT, no station
        addresses, no SM/FMMU/watchdog setup) once it says ready."""
        self._running().kill()
        while self._running().poll() is None:
            yield 0.001
        yield gap_s
        self.restarts += 1
        yield from self._start()

    def flap(self, down_s: float = 0.1) -> Fault:
        """The emulator's end of the wire goes down and up again (cable pulled and replugged)."""
        yield from self._link("down")
        try:
            yield down_s
        finally:
            yield from self._link("up")

    def drop(self, frames: int = 5) -> Fault:
        """The next `frames` replies are lost on the way back."""
        self.command(f"drop-replies {frames}")
        yield 0.0

    def _link(self, updown: str) -> Fault:
        proc = subprocess.Popen(["ip", "-n", self.segment.namespace, "link", "set", self.segment.emulator_iface,
                                 updown], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        while proc.poll() is None:
            yield 0.001

    def close(self) -> None:
        proc, self.process = self.process, None
        if proc is None or proc.poll() is not None:
            return
        proc.send_signal(signal.SIGCONT)
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def run(fault: Fault) -> None:
    """Inject a fault, sleeping through its waits."""
    for wait_s in fault:
        time.sleep(wait_s)


class FaultRunner:
    """Advances one fault from a cyclic loop: `step()` once per cycle, never blocking."""

    def __init__(self, fault: Fault, clock=time.monotonic):
        self._fault = fault
        self._clock = clock
        self._resume_at = clock()
        self.started_s: float | None = None
        self.ended_s: float | None = None

    @property
    def done(self) -> bool:
        return self.ended_s is not None

    def step(self) -> None:
        if self.done or self._clock() < self._resume_at:
            return
        if self.started_s is None:
            self.started_s = self._clock()
        try:
            self._resume_at = self._clock() + next(self._fault)
        except StopIteration:
            self.ended_s = self._clock()
