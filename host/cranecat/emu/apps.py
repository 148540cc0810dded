"""Application side of the emulated slaves: what the Arduino firmware does through the PDI.

Each slave gets a `SlaveApplication` whose `step(pdi, now_s)` runs one firmware loop
iteration: read the master's outputs (latest complete SM buffer), compute, publish inputs.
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


PLANT_SUBSTEP_S = 0.001      # as cranecat.sim: the plant integrates at <= 1 ms


@dataclass(frozen=True)
class PlantSetup:
    """How the plant side is built; `scenario` brings the scenario's tilt profile and
    sensor faults (as `cranecat sim` does), `controller` picks the input firmware filter."""
    seed: int = 0
    params_path: str | None = None
    scenario: str | None = None
    controller: str = "cranecat"


class PlantWorld:
    """The crane plant shared by both firmware models; stepped in real (emulator) time with
    the counts the output slave last applied."""

    def __init__(self, setup: PlantSetup = PlantSetup()):
        from cranecat.plant import CranePlant, PlantParams
        self.setup = setup
        self.scenario = _load_scenario(setup.scenario, setup.controller) if setup.scenario else None
        tilt = self.scenario.tilt if self.scenario is not None else None
        self.plant = CranePlant(PlantParams.load(setup.params_path), seed=setup.seed, tilt=tilt)
        self.applied: list[int] | None = None
        self._t = 0.0

    def advance(self, now_s: float, neutral: list[int]) -> None:
        """Integrate up to firmware time now_s (zero-order hold on the applied counts)."""
        counts = self.applied if self.applied is not None else neutral
        while self._t < now_s - 1e-12:
            h = min(PLANT_SUBSTEP_S, now_s - self._t)
            self.plant.step(h, counts)
            self._t += h


def _load_scenario(name: str, controller: str):
    from cranecat.control import ControlConfig
    from cranecat.sim.scenarios import make_scenario
    return make_scenario(name, ControlConfig.load(None, controller))


class PlantOutputApp:
    """Output slave firmware model (clamps, neutral on not-OP / watchdog / heartbeat loss)."""

    def __init__(self, world: PlantWorld):
        from cranecat.pdo import codec
        from cranecat.plant import OutputSlaveModel
        self.world = world
        self.model = OutputSlaveModel()
        self.rx = codec("output_slave", "rx")
        self.tx = codec("output_slave", "tx")
        self.last_status = 0

    def step(self, pdi: PdiPort, now_s: float) -> None:
        raw = pdi.read_outputs()
        record = self.rx.decode_fast(raw) if raw is not None and len(raw) == self.rx.size else None
        tx = self.model.process(record, now_s, op=pdi.operational, watchdog_ok=pdi.watchdog_ok)
        self.world.applied = list(self.model.applied)
        self.last_status = tx["status"]
        pdi.write_inputs(self.tx.encode_fast(tx))

    def summary(self) -> str:
        applied = ",".join(str(count) for count in self.model.applied)
        return f"app=plant applied={applied} status=0x{self.last_status:02x}"


class PlantInputApp:
    """Input slave firmware model: samples the plant (encoders, ToF, IMU) every step."""

    def __init__(self, world: PlantWorld):
        from cranecat.pdo import codec
        from cranecat.plant import InputSlaveModel, OutputSlaveModel
        from cranecat.sim.runner import FIRMWARE_FILTER    # each controller has its input firmware
        self.world = world
        self.model = InputSlaveModel(world.plant, filter=FIRMWARE_FILTER[world.setup.controller])
        for fault in (world.scenario.faults if world.scenario is not None else ()):
            self.model.inject(*fault)
        self.neutral = OutputSlaveModel().neutral
        self.rx = codec("input_slave", "rx")
        self.tx = codec("input_slave", "tx")
        self.last: dict = {}

    def step(self, pdi: PdiPort, now_s: float) -> None:
        self.world.advance(now_s, self.neutral)
        raw = pdi.read_outputs()
        record = self.rx.decode_fast(raw) if raw is not None and len(raw) == self.rx.size else None
        self.last = self.model.process(record, now_s)
        pdi.write_inputs(self.tx.encode_fast(self.last))

    def summary(self) -> str:
        q = ",".join(f"{value:.4f}" for value in self.world.plant.q)
        return (f"app=plant sample_counter={self.last.get('sample_counter', 0)} q={q}"
                f" tilt_deg={self.world.plant.tilt_deg:.3f}")


def build_applications(kind: str, keys: list[str], setup: PlantSetup = PlantSetup()) -> dict[str, SlaveApplication]:
    """kind 'loopback' or 'plant' -> {slave key: application}. Raises ImportError when the
    plant models (cranecat.plant / cranecat.pdo) are not importable."""
    if kind == "loopback":
        return {key: LoopbackApp() for key in keys}
    if kind != "plant":
        raise ValueError(f"unknown application kind {kind!r} (plant, loopback)")
    world = PlantWorld(setup)
    factories = {"output_slave": lambda: PlantOutputApp(world), "input_slave": lambda: PlantInputApp(world)}
    return {key: factories[key]() if key in factories else LoopbackApp() for key in keys}


def counter_of(inputs: bytes) -> int:
    """The LoopbackApp step counter at the end of an input image (tests, tools)."""
    width = min(4, len(inputs))
    return struct.unpack("<I", inputs[-width:].ljust(4, b"\x00"))[0]
