"""Fixtures for end-to-end tests: a private namespace + veth pair with the emulated segment.

Every namespace is created by the fixture and deleted afterwards (with its veth pair); the
emulator runs as a separate process inside it, the pysoem master in the test process opens
its raw socket inside it (setns) — so no frame leaves the namespace.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from cranecat.ethercat.bus import BusConfig
from cranecat.sandbox.emulator import running_emulator
from cranecat.netns import namespace_support, veth_segment
from cranecat.ethercat.pysoem_bus import PysoemBus

REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "tests" / "reference"


def _skip_reason() -> str | None:
    reason = namespace_support()
    if reason:
        return f"end-to-end EtherCAT test needs a network namespace: {reason}"
    if importlib.util.find_spec("cranecat.emu.__main__") is None:
        return "the emulated segment (cranecat.emu) is not available"
    return None


@pytest.fixture
def needs_netns():
    reason = _skip_reason()
    if reason:
        pytest.skip(reason)


@pytest.fixture
def make_emulator(needs_netns, tmp_path):
    """Factory: start an emulator with extra CLI args on a fresh namespace; all torn down after."""
    import contextlib

    stack = contextlib.ExitStack()

    def start(*extra_args: str):
        segment = stack.enter_context(veth_segment())
        workdir = tmp_path / segment.namespace
        workdir.mkdir()
        return stack.enter_context(running_emulator(segment, list(extra_args), workdir=str(workdir)))

    with stack:
        yield start


@pytest.fixture
def emulator(make_emulator):
    """Default emulated segment (both cranecat slaves, plant application)."""
    return make_emulator()


def open_bus(emu, **options) -> PysoemBus:
    bus = PysoemBus(emu.iface, BusConfig(**options), netns=emu.segment.namespace)
    bus.open()
    return bus


@pytest.fixture
def bus_factory():
    """Opens PysoemBus instances on an emulator; closes them afterwards."""
    opened = []

    def make(emu, **options):
        bus = open_bus(emu, **options)
        opened.append(bus)
        return bus

    yield make
    for bus in opened:
        bus.close()

