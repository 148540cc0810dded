"""Checks of the files and directories a command names, made before any work starts.

A command that would fail on its --out directory after a 60 s run fails here instead, in
one line and with the documented exit code (cranecat.errors), having written nothing:
an input path that does not name a readable file is a bad argument (2), an output place
that cannot be written is an I/O error (1).
"""
from __future__ import annotations

import math
import os
from pathlib import Path

from cranecat.errors import DeviceIOError, InputError


def input_file(path: Path, what: str) -> Path:
    """`path` names an existing readable file; a bad one is a bad argument (InputError, exit 2)."""
    if not path.exists():
        raise InputError(f"cannot read {what} {path}: it does not exist")
    if not path.is_file():
        raise InputError(f"cannot read {what} {path}: not a file")
    if not os.access(path, os.R_OK):
        raise InputError(f"cannot read {what} {path}: permission denied")
    return path


def output_dir(path: Path, what: str = "output directory") -> Path:
    """`path` is, or can be created as, a writable directory. Creates nothing: the nearest
    existing ancestor must be a writable directory (or `path` itself one)."""
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise DeviceIOError(f"{what} {path}: {probe} is not a directory")
    if not os.access(probe, os.W_OK | os.X_OK) or _is_pseudo_fs(probe):
        raise DeviceIOError(f"{what} {path}: {probe} is not writable")
    return path


def output_file(path: Path, what: str = "output file") -> Path:
    """`path` can be written: its directory is (or can be made) writable, and it is no directory."""
    if path.is_dir():
        raise DeviceIOError(f"{what} {path} is a directory")
    if path.exists() and not os.access(path, os.W_OK):
        raise DeviceIOError(f"{what} {path} is not writable")
    output_dir(path.parent, f"directory of {what}")
    return path


def positive_seconds(value: float | None, option: str = "--duration") -> float | None:
    """None, or a finite number of seconds > 0 (InputError otherwise)."""
    if value is not None and not (math.isfinite(value) and value > 0):
        raise InputError(f"{option} must be a positive number of seconds, got {value:g}")
    return value


def _is_pseudo_fs(path: Path) -> bool:
    """/proc and /sys pass os.access for root but take no new files."""
    resolved = path.resolve()
    return any(resolved == Path(p) or Path(p) in resolved.parents for p in ("/proc", "/sys"))
