"""The emulated slaves' applications are the firmware on the crane plant.

Each slave's firmware (back end `native`: its code built for the host; `simavr`: the .elf
image in simavr) runs on the Python ESC's memory (process RAM, AL status, SM watchdog as
SOEM sees them over the veth) through its own Lan9252 driver and the emu_esc SPI model.
Every emulator step runs each firmware loop up to the step's time (simavr: lets its AVR
thread run towards it); the input slave's step first integrates the plant with the pulses
the output slave's PCA9685 drives, then sets the sensors from the plant. What a firmware
wrote into its input SyncManager area is handed to the ESC's SyncManager, as the LAN9252
does at the end of a PDI write.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from .diag_pty import DiagPty
from .firmware_slaves import (FAULT_ABSENT, FAULT_NACK, INPUT_DEVICES, INPUTS_ADDR, PLANT_STEP_S, FirmwareInputSlave,
                              FirmwareOutputSlave, PlantDrive)

DEVICE_FAULTS = {"absent": FAULT_ABSENT, "nack": FAULT_NACK}


class PlantWorld:
    """The crane plant shared by both slaves' firmware; stepped in emulator time."""

    def __init__(self, setup):
        from cranecat.plant import CranePlant, PlantParams
        from cranecat.sim.runner import FIRMWARE_FILTER    # each controller has its input firmware build
        self.setup = setup
        self.scenario = _load_scenario(setup.scenario, setup.controller) if setup.scenario else None
        tilt = self.scenario.tilt if self.scenario is not None else None
        self.plant = CranePlant(PlantParams.load(setup.params_path), seed=setup.seed, tilt=tilt)
        self.variant = FIRMWARE_FILTER[setup.controller]
        faults = self.scenario.faults if self.scenario is not None else ()
        if setup.firmware == "simavr" and any(name == "frozen" for name, _start, _end in faults):
            raise ValueError(f"scenario {setup.scenario!r} hangs the input MCU ('frozen'): that needs "
                             "--firmware native")
        self.drive = PlantDrive(self.plant, faults)
        self.ticks = [0] * 6            # the output slave's PCA9685 pulses (0 = none)
        self._t = 0.0

    def advance(self, now_s: float) -> None:
        """Integrate up to now_s with the pulses the PCA9685 drives (zero-order hold)."""
        while self._t < now_s - 1e-12:
            h = min(PLANT_STEP_S, now_s - self._t)
            self.drive.drive(self.ticks, h)
            self._t += h


def _load_scenario(name: str, controller: str):
    from cranecat.control import ControlConfig
    from cranecat.sim.scenarios import make_scenario
    return make_scenario(name, ControlConfig.load(None, controller))


class _FirmwareApp:
    slave_class: type[FirmwareInputSlave] | type[FirmwareOutputSlave] = FirmwareInputSlave
    key = "input_slave"

    def __init__(self, world: PlantWorld):
        self.world = world
        self.slave: Any = None          # the slave_class instance once booted
        self._published = 0
        self.last: dict = {}
        self.diag: DiagPty | None = None     # the firmware's serial port, once booted

    @property
    def diag_path(self) -> str | None:
        """Where `cranecat diag --port` reaches this slave's firmware (None: no pty)."""
        return self.diag.path if self.diag is not None else None

    def _boot(self, pdi) -> None:
        self.slave = self.slave_class(self.world.variant, pdi.memory, self.world.setup.firmware)
        self._prepare(self.slave)
        self._open_diag(self.slave)
        self.slave.begin()

    def _open_diag(self, slave) -> None:
        """The firmware's diag channel on a pty (before begin: the ID line is its first)."""
        setup = self.world.setup
        if not setup.diag_pty:
            return
        slave.enable_diag()
        link = Path(setup.diag_link_dir) / self.key if setup.diag_link_dir else None
        if self.diag is not None:
            self.diag.close()
        self.diag = DiagPty(slave.diag_read, slave.diag_write, link=link)

    def _pump_diag(self) -> None:
        if self.diag is not None:
            self.diag.pump()

    def _prepare(self, slave) -> None:
        pass

    def _publish(self, pdi) -> None:
        writes, image = self.slave.inputs_image(pdi.memory, pdi.input_size, self._published)
        if image is not None:
            self._published = writes
            pdi.write_inputs(image)

    def close(self) -> None:
        if self.diag is not None:
            self.diag.close()
            self.diag = None
        if self.slave is not None:
            self.slave.close()

    def _fault(self, device: str, fault: str) -> int:
        if fault not in DEVICE_FAULTS:
            raise ValueError(f"fault must be one of {', '.join(DEVICE_FAULTS)}, got {fault!r}")
        if self.slave is None:
            raise ValueError("the firmware has not booted yet")
        return DEVICE_FAULTS[fault]


class FirmwareOutputApp(_FirmwareApp):
    slave_class = FirmwareOutputSlave
    key = "output_slave"

    def __init__(self, world: PlantWorld):
        super().__init__(world)
        from cranecat.pdo import codec
        self._tx = codec("output_slave", "tx")
        self._memory = None

    def step(self, pdi, now_s: float) -> None:
        if self.slave is None:
            self._boot(pdi)
            self._memory = pdi.memory
        self.slave.run_until(now_s)
        self.world.ticks = self.slave.ticks()
        self._publish(pdi)
        self._pump_diag()

    def device_fault(self, device: str, fault: str, on: bool) -> None:
        kind = self._fault(device, fault)
        if device != "pca":
            raise ValueError(f"the output slave has one device, pca; got {device!r}")
        self.slave.set_pca_fault(kind, on)

    def summary(self) -> str:
        """applied = the pulses on the valve servos' PCA9685 channels (0 = none), status =
        the firmware's TxPDO status word."""
        ticks = ",".join(str(tick) for tick in self.world.ticks)
        status = 0
        if self._memory is not None:
            status = self._tx.decode_fast(bytes(self._memory[INPUTS_ADDR:INPUTS_ADDR + self._tx.size]))["status"]
        iterations = self.slave.iterations if self.slave is not None else 0
        firmware_s = self.slave.now_s if self.slave is not None else 0.0
        return (f"app=plant backend={self.world.setup.firmware} applied={ticks} status=0x{status:02x}"
                f" firmware_iterations={iterations} firmware_s={firmware_s:.3f}")


class FirmwareInputApp(_FirmwareApp):
    slave_class = FirmwareInputSlave

    def _prepare(self, slave) -> None:
        self.world.drive.prepare(slave)

    def step(self, pdi, now_s: float) -> None:
        if self.slave is None:
            self._boot(pdi)
        world = self.world
        world.advance(now_s)
        world.drive.sense(self.slave, now_s)
        world.drive.run_input(self.slave, now_s)
        self._publish(pdi)
        self._pump_diag()

    def device_fault(self, device: str, fault: str, on: bool) -> None:
        kind = self._fault(device, fault)
        if device not in INPUT_DEVICES:
            raise ValueError(f"device must be one of {', '.join(INPUT_DEVICES)}, got {device!r}")
        self.slave.set_fault(device, kind, on)

    def summary(self) -> str:
        q = ",".join(f"{value:.4f}" for value in self.world.plant.q)
        iterations = self.slave.iterations if self.slave is not None else 0
        firmware_s = self.slave.now_s if self.slave is not None else 0.0
        return (f"app=plant backend={self.world.setup.firmware} firmware=input_slave/{self.world.variant}"
                f" iterations={iterations} q={q}"
                f" tilt_deg={self.world.plant.tilt_deg:.3f} firmware_s={firmware_s:.3f}"
                f" plant_s={self.world.plant.t:.3f}")


def firmware_applications(setup) -> dict:
    world = PlantWorld(setup)
    return {"output_slave": FirmwareOutputApp(world), "input_slave": FirmwareInputApp(world)}
