"""The two slaves' firmware and the plant around it.

`FirmwareInputSlave` / `FirmwareOutputSlave` wrap one firmware instance each: its clock,
its emulated I2C devices and its LAN9252 PDI model. Two back ends behind one C ABI:
`native`, the firmware's code built for the host (cranecat.emu.firmware_lib, a virtual
clock that only the loop advances), and `simavr`, the real .elf in simavr
(cranecat.emu.firmware_simavr, a board thread per AVR that chases the time it is given).
The PDI either works on an ESC memory the caller owns (the emulated EtherCAT segment: the
Python ESC's memory that SOEM reads and writes) or on its own, with the host as an ideal
master (`cranecat sim`, native only).

`FirmwareCrane` is the whole crane for `cranecat sim`: plant, sensor physics and both
firmwares on one virtual clock, advanced in 1 ms plant steps.
"""
from __future__ import annotations

import ctypes

from . import firmware_lib, firmware_simavr

BACKENDS = ("native", "simavr")
INPUT, OUTPUT = 0, 1
AL_SAFEOP, AL_OP = 4, 8
SM_WATCHDOG_US = 100_000          # the ESC's power-on SM watchdog (2498 / 1000 -> 100 ms)
INPUTS_ADDR = 0x1200              # SM1, where the firmware's Lan9252 driver writes the TxPDO
PLANT_STEP_S = 0.001              # plant integration and sensor update period
# The boards power up before the master starts: by then every sensor (ToF: init,
# calibration, first range) has been read and published.
BOOT_S = 0.5
DIAG_CHUNK = 256                  # bytes per ccs_diag_read call

# The seed comparison build (MA-32 tilt) runs at the seed sketch's pace: each pass of its
# loop read every sensor and printed ~46 characters at 9600 baud, ~20 Hz (seed-facts); here
# that print follows every completed sample set that carries a new ToF range.
SEED_PRINT_S = 46 * 10 / 9600
SEED_PACED_VARIANTS = ("ma32",)

# Device numbers of ccs_set_fault (firmware/hostsim/hostsim.cpp).
INPUT_DEVICES = {"enc1": 0, "enc2": 1, "enc3": 2, "tof": 3, "imu": 4, "mux": 5}
FAULT_ABSENT, FAULT_NACK = 0, 1
# Scenario fault names: a sensor that NACKs, a ToF that stops delivering new ranges (its
# measurement never completes), a hung input MCU.
FAULTS = ("tof_stuck", "tof_fail", "imu_fail", "enc1_fail", "enc2_fail", "enc3_fail", "frozen")


def _ns(t_s: float) -> int:
    return max(0, int(round(t_s * 1e9)))


def load(backend: str, variant: str):
    """The ccs_* library of a back end (FirmwareBuildError: missing, stale, not installed)."""
    if backend == "simavr":
        return firmware_simavr.load(variant)
    if backend != "native":
        raise ValueError(f"firmware back end must be one of {', '.join(BACKENDS)}, got {backend!r}")
    return firmware_lib.load(variant)


class FirmwareSlave:
    kind = INPUT

    def __init__(self, variant: str = "complementary", esc_memory: bytearray | None = None,
                 backend: str = "native"):
        self.lib = lib = load(backend, variant)
        self.variant = variant
        self.backend = backend
        if backend == "simavr" and esc_memory is None:
            raise ValueError("the simavr back end runs on an emulated segment's ESC memory (no ideal master)")
        self.handle = lib.ccs_create(self.kind)
        if not self.handle:
            raise MemoryError("firmware host build: cannot create a slave")
        sizes = lib.ccs_pdo_sizes(self.kind)
        self.rx_size, self.tx_size = sizes & 0xFFFF, sizes >> 16
        self._tx_buf = (ctypes.c_uint8 * self.tx_size)()
        self._memory = None
        if esc_memory is not None:
            self._memory = (ctypes.c_uint8 * len(esc_memory)).from_buffer(esc_memory)
            lib.ccs_attach_esc_memory(self.handle, self._memory, len(esc_memory))
        else:
            # The ideal master: SAFEOP until its first outputs, then OP (as SAFEOP->OP waits
            # for a first output frame on the real ESC).
            lib.ccs_master_set_al(self.handle, AL_SAFEOP, SM_WATCHDOG_US)
        self._op = False
        self.iterations = 0
        self._started = False

    def begin(self) -> None:
        if self.backend == "simavr":
            env = (firmware_simavr.INPUT_ENVS[self.variant] if self.kind == INPUT
                   else firmware_simavr.OUTPUT_ENV)
            err = ctypes.create_string_buffer(256)
            if not self.lib.ccs_load_elf(self.handle, str(firmware_simavr.image_path(env)).encode(), err, 256):
                raise firmware_lib.FirmwareBuildError(f"simavr: {err.value.decode(errors='replace')}")
        self.lib.ccs_begin(self.handle)
        self._started = True

    # the firmware's diag serial port (docs/diag-protocol.md)
    def enable_diag(self) -> None:
        """Give the firmware its diag channel on a host serial port; before begin()."""
        self.lib.ccs_enable_diag(self.handle)
        self._diag_buf = (ctypes.c_uint8 * DIAG_CHUNK)()

    def diag_read(self) -> bytes:
        """What the firmware wrote to its serial port since the last call."""
        out = bytearray()
        while True:
            n = self.lib.ccs_diag_read(self.handle, self._diag_buf, DIAG_CHUNK)
            out += bytes(self._diag_buf[:n])
            if n < DIAG_CHUNK:
                return bytes(out)

    def diag_write(self, data: bytes) -> None:
        """Bytes arriving on the firmware's serial port; what does not fit its RX buffer is
        lost, as on a UART."""
        self.lib.ccs_diag_write(self.handle, data, len(data))

    def run_until(self, t_s: float) -> int:
        """Run the firmware loop until its clock reaches t_s (firmware time)."""
        n = self.lib.ccs_run_until_ns(self.handle, _ns(t_s))
        self.iterations += n
        return n

    def stall_until(self, t_s: float) -> None:
        """Time passes, the loop does not run (a hung MCU; the host build's virtual clock only)."""
        if self.backend == "simavr":
            raise ValueError("the 'frozen' fault (a hung MCU) needs --firmware native: a real AVR in simavr "
                             "cannot stop its loop")
        self.lib.ccs_stall_until_ns(self.handle, _ns(t_s))

    @property
    def now_s(self) -> float:
        return self.lib.ccs_now_ns(self.handle) * 1e-9

    @property
    def pram_writes(self) -> int:
        return self.lib.ccs_pram_writes(self.handle)

    def inputs_image(self, memory: bytearray, size: int, seen: int) -> tuple[int, bytes | None]:
        """(a count that moves with every new image, the image the firmware last wrote to
        its input SyncManager area or None while the count is still `seen`). simavr's AVR
        runs beside the caller: only a completed process RAM write is handed over, never
        one the AVR is in the middle of."""
        if self.backend == "simavr":
            count = self.lib.ccs_inputs_image(self.handle, self._tx_buf, self.tx_size)
            return count, (bytes(self._tx_buf)[:size] if count != seen else None)
        count = self.pram_writes
        return count, (bytes(memory[INPUTS_ADDR:INPUTS_ADDR + size]) if count != seen else None)

    # ideal master (own ESC memory only)
    def master_write(self, data: bytes) -> None:
        self.lib.ccs_master_write_outputs(self.handle, data, len(data))
        if not self._op:
            self._op = True
            self.lib.ccs_master_set_al(self.handle, AL_OP, SM_WATCHDOG_US)

    def master_read(self) -> bytes:
        self.lib.ccs_master_read_inputs(self.handle, self._tx_buf, self.tx_size)
        return bytes(self._tx_buf)

    def close(self) -> None:
        if self.handle:
            self.lib.ccs_destroy(self.handle)
            self.handle = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:       # interpreter shutdown: the library may be gone already
            pass


class FirmwareInputSlave(FirmwareSlave):
    kind = INPUT

    def __init__(self, variant: str = "complementary", esc_memory: bytearray | None = None,
                 backend: str = "native"):
        super().__init__(variant, esc_memory, backend)
        if variant in SEED_PACED_VARIANTS and backend == "native":
            self.lib.ccs_set_set_overhead_us(self.handle, int(SEED_PRINT_S * 1e6))
        self._raw = (ctypes.c_uint16 * 3)()
        self._accel = (ctypes.c_float * 3)()
        self._gyro = (ctypes.c_float * 3)()

    def store_zero(self, offsets: list[int]) -> None:
        """Encoder zero record in the slave's EEPROM (a calibrated crane); before begin()."""
        if not self.lib.ccs_store_zero(self.handle, (ctypes.c_int32 * 3)(*offsets)):
            raise RuntimeError("firmware ZeroStore refused the zero record")

    def set_tof_period(self, period_s: float) -> None:
        self.lib.ccs_set_tof_measurement_us(self.handle, int(period_s * 1e6))

    def set_inputs(self, raw: list[int], tof_mm: float, accel, gyro) -> None:
        self._raw[:] = raw          # type: ignore[assignment]  # ctypes arrays take ints; the stubs say c_uint16
        self._accel[:] = accel
        self._gyro[:] = gyro
        mm = min(max(int(round(tof_mm)), 0), 0xFFFF)
        self.lib.ccs_set_inputs(self.handle, self._raw, mm, self._accel, self._gyro)

    def set_fault(self, device: str, fault: int, on: bool) -> None:
        self.lib.ccs_set_fault(self.handle, INPUT_DEVICES[device], fault, 1 if on else 0)


class FirmwareOutputSlave(FirmwareSlave):
    kind = OUTPUT

    def __init__(self, variant: str = "complementary", esc_memory: bytearray | None = None,
                 backend: str = "native"):
        super().__init__(variant, esc_memory, backend)
        self._ticks = (ctypes.c_uint16 * 6)()
        self._first = self.lib.ccs_output_first_channel()

    def ticks(self) -> list[int]:
        """Pulse length (PCA ticks) on each servo's PCA9685 channel; 0 = no pulse."""
        self.lib.ccs_pca_ticks(self.handle, self._first, 6, self._ticks)
        return list(self._ticks)

    def set_pca_fault(self, fault: int, on: bool) -> None:
        self.lib.ccs_set_fault(self.handle, 0, fault, 1 if on else 0)


class SensorFaults:
    """Scenario faults [(name, start_s, end_s)] applied to the input slave's devices."""

    STUCK_MEASUREMENT_S = 3600.0

    def __init__(self, faults=(), tof_period_s: float = 0.033):
        self.tof_period_s = tof_period_s
        self.faults = []
        for name, start, end in faults:
            if name not in FAULTS:
                raise ValueError(f"fault must be one of {FAULTS}, got {name!r}")
            self.faults.append((name, float(start), float(end)))
        self._on: set[str] = set()

    def active(self, name: str, t_s: float) -> bool:
        return any(n == name and start <= t_s < end for n, start, end in self.faults)

    def apply(self, slave: FirmwareInputSlave, t_s: float) -> None:
        if not self.faults:
            return
        for name in {n for n, _, _ in self.faults}:
            on = self.active(name, t_s)
            if on == (name in self._on):
                continue
            (self._on.add if on else self._on.discard)(name)
            if name.endswith("_fail"):
                slave.set_fault(name[:-5], FAULT_NACK, on)
            elif name == "tof_stuck":
                slave.set_tof_period(self.STUCK_MEASUREMENT_S if on else self.tof_period_s)


def neutral_counts() -> list[int]:
    from cranecat.pdo import servo_limits      # generated from esi/slaves.yaml
    return [neutral for _, _, _, neutral in servo_limits()]


class PlantDrive:
    """The plant side of both slaves: sets the input slave's sensors from the plant and
    integrates the plant with the pulses the output slave's PCA9685 drives. A channel
    without a pulse keeps its servo where the last pulse left it (neutral at power-on)."""

    def __init__(self, plant, faults=()):
        from cranecat.plant.devices import SensorPhysics
        self.plant = plant
        self.physics = SensorPhysics(plant)
        self.faults = SensorFaults(faults, plant.params.sensors.tof_period_s)
        self.counts = neutral_counts()
        self._tof_mm = self.physics.tof_mm(0.0)

    def prepare(self, slave: FirmwareInputSlave) -> None:
        slave.store_zero(self.physics.zero_counts)
        slave.set_tof_period(self.plant.params.sensors.tof_period_s)
        self.sense(slave, 0.0)

    def sense(self, slave: FirmwareInputSlave, t_s: float) -> None:
        self.faults.apply(slave, t_s)
        self._tof_mm = self.physics.tof_mm(t_s)
        accel, gyro = self.physics.imu()
        slave.set_inputs(self.physics.encoder_raw(), self._tof_mm, accel, gyro)

    def run_input(self, slave: FirmwareInputSlave, t_s: float) -> None:
        if self.faults.active("frozen", t_s):
            slave.stall_until(t_s)
        else:
            slave.run_until(t_s)

    def drive(self, ticks: list[int], h: float) -> None:
        counts = self.counts
        for i, tick in enumerate(ticks):
            if tick:
                counts[i] = tick
        self.plant.step(h, counts)


class FirmwareCrane:
    """Plant + both firmwares with the host as an ideal master (AL OP, SM watchdog 100 ms).
    Scenario time 0 is BOOT_S after power-on; the plant rests at its initial pose until then."""

    def __init__(self, plant, variant: str = "complementary", faults=()):
        self.plant = plant
        self.drive = PlantDrive(plant, faults)
        self.input = FirmwareInputSlave(variant)
        self.output = FirmwareOutputSlave(variant)
        self.drive.prepare(self.input)
        self.input.begin()
        self.output.begin()
        self.input.run_until(BOOT_S)
        self.output.run_until(BOOT_S)
        self.t = 0.0

    def advance(self, now_s: float) -> None:
        """Firmware and plant up to now_s, in plant steps of <= 1 ms."""
        drive, inp, out = self.drive, self.input, self.output
        while self.t < now_s - 1e-12:
            h = min(PLANT_STEP_S, now_s - self.t)
            drive.sense(inp, self.t)
            t = self.t + h
            drive.run_input(inp, t + BOOT_S)
            out.run_until(t + BOOT_S)
            drive.drive(out.ticks(), h)
            self.t = t

    @property
    def q(self):
        return self.plant.q

    def close(self) -> None:
        self.input.close()
        self.output.close()
