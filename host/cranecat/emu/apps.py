"""Application side of the emulated slaves: what runs behind each ESC's PDI.

Each slave gets a `SlaveApplication` whose `step(pdi, now_s)` runs the application up to
now_s: the crane's own firmware (cranecat.emu.firmware_apps, app kind "plant") or a loopback.
Like the EasyCAT library, an application only sees outputs in OP with a running watchdog;
otherwise it is told so through the `PdiPort` flags and must act safe on its own.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Protocol

from .esc import Esc


class PdiPort:
    """The slice of an ESC an application may touch (the PDI side)."""

    def __init__(self, esc: Esc):
        self._esc = esc

    @property
    def key(self) -> str:
        return self._esc.key

    @property
    def operational(self) -> bool:
        return self._esc.operational

    @property
    def watchdog_ok(self) -> bool:
        return self._esc.watchdog.status_ok

    @property
    def output_size(self) -> int:
        return self._esc.output_size

    @property
    def input_size(self) -> int:
        return self._esc.input_size

    def read_outputs(self) -> bytes | None:
        """Latest complete output buffer written by the master; None before the first."""
        return self._esc.pdi_read_outputs()

    def write_inputs(self, data: bytes) -> None:
        self._esc.pdi_write_inputs(data)

    @property
    def memory(self) -> bytearray:
        """The ESC memory the LAN9252 PDI reaches (process RAM, AL status, SM watchdog)."""
        return self._esc.mem

    # mailbox SyncManagers (slaves with a mailbox: cranecat.emu.beckhoff)
    @property
    def al_state(self) -> int:
        return self._esc.al_state

    def read_mailbox(self) -> bytes | None:
        return self._esc.pdi_read_mailbox()

    def write_mailbox(self, data: bytes) -> bool:
        return self._esc.pdi_write_mailbox(data)

    @property
    def mailbox_in_size(self) -> int:
        return self._esc.mailbox_in_size


class SlaveApplication(Protocol):
    def step(self, pdi: PdiPort, now_s: float) -> None: ...


class LoopbackApp:
    """Needs nothing but the ESC: the last min(4, size) input bytes carry a little-endian
    step counter (the master can see the slave is alive); the bytes before them echo the
    outputs from offset 0."""

    def __init__(self) -> None:
        self.steps = 0

    def step(self, pdi: PdiPort, now_s: float) -> None:
        self.steps += 1
        size = pdi.input_size
        if size == 0:
            return
        outputs = pdi.read_outputs() or b""
        counter_bytes = min(4, size)
        image = bytearray(size)
        echo = outputs[:size - counter_bytes]
        image[:len(echo)] = echo
        counter = (self.steps & ((1 << (8 * counter_bytes)) - 1)).to_bytes(counter_bytes, "little")
        image[size - counter_bytes:] = counter
        pdi.write_inputs(bytes(image))

    def summary(self) -> str:
        return f"app=loopback steps={self.steps}"


@dataclass(frozen=True)
class PlantSetup:
    """How the plant side is built; `scenario` brings the scenario's tilt profile and
    sensor faults (as `cranecat sim` does), `controller` picks the input firmware filter."""
    seed: int = 0
    params_path: str | None = None
    scenario: str | None = None
    controller: str = "cranecat"
    #: How the firmware runs: "native" (built for the host) or "simavr" (the .elf images).
    firmware: str = "native"
    #: Each firmware's diag serial port on a pseudo-terminal (cranecat.emu.diag_pty);
    #: `diag_link_dir` adds a stable symlink DIR/<slave key> to it.
    diag_pty: bool = True
    diag_link_dir: str | None = None


def build_applications(kind: str, keys: list[str], setup: PlantSetup = PlantSetup()) -> dict[str, SlaveApplication]:
    """kind 'loopback' or 'plant' (the slaves' firmware on the crane plant) -> {slave key:
    application}. FirmwareBuildError when the firmware's host build is missing or stale."""
    if kind == "loopback":
        return {key: LoopbackApp() for key in keys}
    if kind != "plant":
        raise ValueError(f"unknown application kind {kind!r} (plant, loopback)")
    from .firmware_apps import firmware_applications
    firmware = firmware_applications(setup)
    return {key: firmware[key] if key in firmware else LoopbackApp() for key in keys}


def counter_of(inputs: bytes) -> int:
    """The LoopbackApp step counter at the end of an input image (tests, tools)."""
    width = min(4, len(inputs))
    return struct.unpack("<I", inputs[-width:].ljust(4, b"\x00"))[0]
