"""Optional real-time scheduling (SCHED_FIFO) for the master and the emulator.

On a loaded host, ordinary scheduling delays a cycle by milliseconds now and then; a FIFO
priority takes the master (and the emulator) ahead of batch work. Both loops sleep every
cycle, so they cannot starve the machine. Needs root (CAP_SYS_NICE).
"""
from __future__ import annotations

import contextlib
import gc
import os
from collections.abc import Iterator


def set_fifo(pid: int, priority: int) -> None:
    """SCHED_FIFO at `priority` (1..99) for process `pid` (0 = this thread)."""
    os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(priority))


@contextlib.contextmanager
def fifo_priority(priority: int | None) -> Iterator[bool]:
    """Run the calling thread at SCHED_FIFO `priority` inside the block; None = unchanged.

    Yields whether the priority was applied (False without the privilege).
    """
    if not priority:
        yield False
        return
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        set_fifo(0, priority)
    except PermissionError:
        yield False
        return
    try:
        yield True
    finally:
        os.sched_setscheduler(0, before[0], before[1])


@contextlib.contextmanager
def steady_gc() -> Iterator[None]:
    """Keep the garbage collector's pauses short inside a cyclic loop.

    A full collection walks every tracked object in the process; in a master that has loaded
    numpy, matplotlib and a test session that is tens of milliseconds, several cycles at
    10 ms. Collecting once and freezing what exists (the setup) leaves the loop's collections
    only the objects made since.
    """
    gc.collect()
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()
