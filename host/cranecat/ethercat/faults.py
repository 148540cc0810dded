"""Faults injected into an emulated segment at process and link level (tests, soak benchmark).

Nothing here touches the slave models: a stall is SIGSTOP/SIGCONT of the emulator process,
a restart is SIGKILL and a fresh `cranecat emu` on the same veth, a flap is the emulator's
veth end set down and up, a drop is the emulator's `drop-replies` control command. Each
method returns when the fault is over (the segment may still need time to answer).
"""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import tempfile
import time
from collections.abc import Sequence

from .emulated import EmulatorProcess, running_emulator
from .netns import VethSegment


class FaultInjector:
    """Owns the emulator process(es) of one segment; `close()` stops whatever runs."""

    def __init__(self, segment: VethSegment, extra_args: Sequence[str] = (), rt_priority: int | None = None):
        self.segment = segment
        self.extra_args = list(extra_args)
        self.rt_priority = rt_priority
        self._stack = contextlib.ExitStack()
        self.emulator: EmulatorProcess = self._start()

    def _start(self) -> EmulatorProcess:
        emu = self._stack.enter_context(running_emulator(
            self.segment, self.extra_args, workdir=tempfile.mkdtemp(prefix="cranecat-emu-")))
        if self.rt_priority:
            from .realtime import set_fifo

            set_fifo(emu.process.pid, self.rt_priority)
        return emu

    def stall(self, seconds: float) -> None:
        """The whole segment stops answering (frames queue up) and then resumes."""
        pid = self.emulator.process.pid
        os.kill(pid, signal.SIGSTOP)
        try:
            time.sleep(seconds)
        finally:
            os.kill(pid, signal.SIGCONT)

    def kill_restart(self, gap_s: float = 0.1) -> None:
        """Power loss of every slave: SIGKILL, then a fresh emulator (INIT, no station
        addresses, no SM/FMMU/watchdog setup) once it says ready."""
        self.emulator.process.kill()
        self.emulator.process.wait()
        time.sleep(gap_s)
        self.emulator = self._start()

    def flap(self, down_s: float = 0.1) -> None:
        """The emulator's end of the wire goes down and up again (cable pulled and replugged)."""
        self._link("down")
        try:
            time.sleep(down_s)
        finally:
            self._link("up")

    def drop(self, frames: int = 5) -> None:
        """The next `frames` replies are lost on the way back."""
        self.emulator.command(f"drop-replies {frames}")

    def _link(self, updown: str) -> None:
        subprocess.run(["ip", "-n", self.segment.namespace, "link", "set", self.segment.emulator_iface, updown],
                       check=True, capture_output=True)

    def close(self) -> None:
        self._stack.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
