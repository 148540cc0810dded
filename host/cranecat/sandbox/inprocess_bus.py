"""A Bus back end over the emulated segment in this process: no socket, no root, no namespace.

`open_bus("inprocess", "emulated")` gives the same Bus as `open_bus("pysoem", "eth0")`, driving
the emulated ESCs (cranecat.emu) with EtherCAT datagrams handed to Segment.handle() instead of
a raw socket. It is a small master of its own, doing what SOEM does for this segment: count the
slaves (BRD), set station addresses (APWR), read each SII through the ESC's EEPROM interface,
map the process data (SyncManagers and FMMUs from the SII, outputs first), arm the SM
watchdog, walk the AL state machine, and exchange the process data in one LRW. So the master
logic above the Bus (EtherCatIO, the session, the CLI's checks) runs in tests without root.

The slave applications (firmware models) step after every frame, at the firmware time the
clock gives; `clock` may be a test's fake clock.
"""
from __future__ import annotations

import struct
import time
from collections.abc import Callable, Mapping
from typing import Any

from cranecat.emu import frame as fr
from cranecat.emu import registers as reg
from cranecat.emu.apps import PdiPort, PlantSetup
from cranecat.emu.build import EmulatedSegment, build_segment
from cranecat.emu.eeprom import BUSY, CMD_READ, CMD_WRITE, ERROR_ACK_COMMAND, WRITE_ENABLE
from cranecat.emu.sii import SM_TYPE_INPUTS, SM_TYPE_OUTPUTS, process_data_sm
from cranecat.esi import sii as sii_format
from cranecat.ethercat.bus import Bus, BusConfig, ExchangeResult, RecoveryEvent, SlaveStatus
from cranecat.ethercat.errors import EepromError, NoSlavesError, NotConfiguredError, StateError
from cranecat.ethercat.segment import ExpectedSlave, FoundSlave, check_identities, check_sizes
from cranecat.ethercat.states import AlState, describe_al_status, state_name

FIRST_STATION = 0x1001
SII_BYTES = 4096
WD_DIVIDER_100US = 2498          # 25 MHz / (2498 + 2) = 100 us per watchdog tick (ETG default)


def wkc_contribution(input_bytes: int, output_bytes: int) -> int:
    """Working-counter share of one slave in an LRW: +1 read, +2 write (as SOEM counts)."""
    return (1 if input_bytes else 0) + (2 if output_bytes else 0)


class SiiPort:
    """SOEM's EEPROM primitives for one slave, through its ESC registers 0x0502..0x050F."""

    def __init__(self, bus: InProcessBus, station: int):
        self._bus = bus
        self._station = station

    def _command(self, control: int, word: int, data: bytes = b"") -> None:
        bus = self._bus
        if data:
            bus.fpwr(self._station, reg.EEPROM_DATA, data)
        bus.fpwr(self._station, reg.EEPROM_CONTROL, struct.pack("<HI", control, word))
        deadline = bus.clock() + 1.0
        while True:
            status = struct.unpack("<H", bus.fprd(self._station, reg.EEPROM_CONTROL, 2))[0]
            if not status & BUSY:
                break
            if bus.clock() > deadline:
                raise EepromError(f"station 0x{self._station:04X}: EEPROM busy for more than 1 s")
            bus.idle(0.0002)
        if status & ERROR_ACK_COMMAND:
            raise EepromError(f"station 0x{self._station:04X}: EEPROM did not acknowledge word 0x{word:04X}")

    def eeprom_read(self, word: int) -> bytes:
        """4 bytes (two words) from `word` on."""
        return self.read8(word)[:4]

    def read8(self, word: int) -> bytes:
        """8 bytes from `word` on (the LAN9252 reads 8 bytes per command)."""
        self._command(CMD_READ, word)
        return self._bus.fprd(self._station, reg.EEPROM_DATA, 8)

    def eeprom_write(self, word: int, data: bytes) -> None:
        self._command(CMD_WRITE | WRITE_ENABLE, word, data[:2])


class InProcessBus(Bus):
    """The Bus interface over an EmulatedSegment in this process (see module doc)."""

    def __init__(self, iface: str = "emulated", config: BusConfig | None = None, *,
                 emulated: EmulatedSegment | None = None, app: str = "plant",
                 plant_setup: PlantSetup | None = None, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep, expected: list[ExpectedSlave] | None = None):
        super().__init__(iface, config, expected)
        self.clock = clock
        self._sleep = sleep
        self._app = app
        self._plant_setup = plant_setup or PlantSetup()
        self.emulated = emulated
        self._found: list[FoundSlave] = []
        self._layout: list[tuple[int, int, int, int, int]] = []   # station, out len, in len, out log, in log
        self._iomap = 0
        self._mapped = False
        self._epoch = 0.0
        self._index = 0
        self._down: set[int] = set()
        self._ports: dict[str, PdiPort] = {}
        self._sii: dict[int, sii_format.SiiImage] = {}      # per position, read by scan()

    # -- datagrams ---------------------------------------------------------------------------
    def _frame(self, command: int, address: int, data: bytes) -> tuple[bytes, int]:
        assert self.emulated is not None
        self._index = (self._index + 1) & 0xFF
        reply = self.emulated.segment.handle(fr.build_frame([(command, self._index, address, data)]))
        if reply is None:
            return bytes(len(data)), 0
        _cmd, _idx, _address, out, wkc = fr.parse_reply(reply)[0]
        return bytes(out), wkc

    def fprd(self, station: int, ado: int, n: int) -> bytes:
        return self._frame(fr.FPRD, station | ado << 16, bytes(n))[0]

    def fpwr(self, station: int, ado: int, data: bytes) -> int:
        return self._frame(fr.FPWR, station | ado << 16, data)[1]

    def _step_applications(self) -> None:
        assert self.emulated is not None
        now = self.clock()
        self.emulated.segment.refresh(now)
        for key, app in self.emulated.applications.items():
            app.step(self._ports[key], now - self._epoch)

    def idle(self, seconds: float) -> None:
        """Let time pass (the firmware models run meanwhile)."""
        self._sleep(seconds)
        self._step_applications()

    # -- life cycle ------------------------------------------------------------------------
    def open(self) -> None:
        if self.emulated is None:
            self.emulated = build_segment(app=self._app, clock=self.clock, plant_setup=self._plant_setup)
        self._ports = {esc.key: PdiPort(esc) for esc in self.emulated.segment.slaves}
        self._epoch = self.clock()
        self._step_applications()

    def scan(self) -> list[FoundSlave]:
        if self.emulated is None:
            raise NotConfiguredError("bus is not open")
        _, count = self._frame(fr.BRD, reg.AL_STATUS << 16, bytes(2))
        if count <= 0:
            raise NoSlavesError(f"no EtherCAT slave answers on {self.iface}")
        found = []
        for position in range(count):
            station = FIRST_STATION + position
            self._frame(fr.APWR, ((-position) & 0xFFFF) | reg.STATION_ADDRESS << 16, struct.pack("<H", station))
            image = self._sii[position] = self._read_sii(station)
            state, code = self._al(station)
            name = image.string(image.general.name_idx, "") if image.general else ""
            found.append(FoundSlave(position, name, image.vendor_id, image.product_code, image.revision,
                                    state, code))
        self._found = found
        self._mapped = False
        return list(found)

    def _read_sii(self, station: int) -> sii_format.SiiImage:
        port = SiiPort(self, station)
        data = b"".join(port.read8(word) for word in range(0, SII_BYTES // 2, 4))
        try:
            return sii_format.parse(data, lenient=True)
        except sii_format.SiiError as exc:
            raise EepromError(f"station 0x{station:04X}: SII does not parse: {exc}") from None

    def map_pdos(self) -> list[FoundSlave]:
        """SyncManagers and FMMUs from each SII (outputs first, then inputs), watchdogs armed;
        the slaves go to SAFEOP."""
        layout, logical, sizes = [], 0, []
        for slave in self._found:
            station = FIRST_STATION + slave.position
            image = self._sii[slave.position]
            out_sm, in_sm = process_data_sm(image, SM_TYPE_OUTPUTS), process_data_sm(image, SM_TYPE_INPUTS)
            for sm in (out_sm, in_sm):
                if sm is not None and sm.length:
                    self.fpwr(station, reg.SM_BASE + 8 * sm.index,
                              struct.pack("<HHBBBB", sm.start, sm.length, sm.control, 0, 1, 0))
            sizes.append((station, out_sm, in_sm))
        for station, out_sm, _ in sizes:
            length = out_sm.length if out_sm else 0
            if out_sm is not None and length:
                self.fpwr(station, reg.FMMU_BASE, _fmmu(logical, length, out_sm.start, 2))
            layout.append([station, length, 0, logical, 0])
            logical += length
        for entry, (station, _, in_sm) in zip(layout, sizes):
            length = in_sm.length if in_sm else 0
            if in_sm is not None and length:
                self.fpwr(station, reg.FMMU_BASE + 16, _fmmu(logical, length, in_sm.start, 1))
            entry[2], entry[4] = length, logical
            logical += length
        self._layout = [(s, o, i, lo, li) for s, o, i, lo, li in layout]
        self._iomap = logical
        for station, out_len, *_ in self._layout:
            if out_len:
                ticks = max(1, round(self.options.watchdog_ms * 10))
                self.fpwr(station, reg.WD_DIVIDER, struct.pack("<H", WD_DIVIDER_100US))
                self.fpwr(station, reg.WD_TIME_PD, struct.pack("<H", min(ticks, 0xFFFF)))
        self._request_all(AlState.PREOP)
        self._request_all(AlState.SAFEOP)
        self._found = [FoundSlave(f.position, f.name, f.vendor_id, f.product_code, f.revision,
                                  *self._al(FIRST_STATION + f.position), input_bytes=entry[2],
                                  output_bytes=entry[1])
                       for f, entry in zip(self._found, self._layout)]
        return list(self._found)

    def config(self) -> list[FoundSlave]:
        found = self.scan()
        if self.options.check_identity:
            check_identities(self.expected, found)
        self.map_pdos()
        if self.options.check_sizes:
            check_sizes(self.expected, self._found)
        self._mapped = True
        return list(self._found)

    def request_op(self) -> None:
        if not self._mapped:
            raise NotConfiguredError("config() must run before request_op()")
        self.exchange({})                 # valid outputs before SAFEOP -> OP (SM0 data checked)
        self._request_all(AlState.OP)

    # -- state machine -----------------------------------------------------------------------
    def _al(self, station: int) -> tuple[int, int]:
        state = struct.unpack("<H", self.fprd(station, reg.AL_STATUS, 2))[0]
        code = struct.unpack("<H", self.fprd(station, reg.AL_STATUS_CODE, 2))[0]
        return state, code

    def _request(self, station: int, wanted: int) -> None:
        self.fpwr(station, reg.AL_CONTROL, struct.pack("<H", wanted))

    def _request_all(self, wanted: int) -> None:
        stations = [FIRST_STATION + f.position for f in self._found]
        for station in stations:
            self._request(station, wanted)
        deadline = self.clock() + self.options.state_timeout_s
        while True:
            states = {station: self._al(station) for station in stations}
            if all(state == wanted for state, _ in states.values()):
                return
            if self.clock() > deadline:
                lines = [f"slave {station - FIRST_STATION + 1} is in {state_name(state)}, "
                         f"AL status {describe_al_status(code)}"
                         for station, (state, code) in states.items() if state != wanted]
                first = next(s for s, (state, _) in states.items() if state != wanted)
                raise StateError(f"cannot reach {state_name(wanted)}: {'; '.join(lines)}",
                                 first - FIRST_STATION, states[first][1])
            if wanted == AlState.OP:
                self.exchange({})         # keep the process data (and the SM watchdog) alive
            self.idle(0.001)

    def state(self) -> list[SlaveStatus]:
        keys = {e.position: e.key for e in self.expected}
        statuses = []
        for f in self._found:
            state, code = self._al(FIRST_STATION + f.position)
            statuses.append(SlaveStatus(f.position, keys.get(f.position), f.name, state, code,
                                        f.position in self._down))
        return statuses

    # -- process data ------------------------------------------------------------------------
    @property
    def expected_wkc(self) -> int:
        return sum(wkc_contribution(i, o) for _, o, i, _, _ in self._layout)

    def exchange(self, outputs: Mapping[str, bytes]) -> ExchangeResult:
        if not self._mapped:
            raise NotConfiguredError("config() and request_op() must run before exchange()")
        iomap = bytearray(self._iomap)
        keys = {e.position: e for e in self.expected}
        for position, (_, out_len, _, out_log, _) in enumerate(self._layout):
            exp = keys.get(position)
            data = outputs.get(exp.key) if exp is not None else None
            if exp is None or data is None:
                continue
            if len(data) != out_len:
                raise ValueError(f"{exp.key}: {len(data)} output bytes, mapped {out_len}")
            iomap[out_log:out_log + out_len] = data
        start = time.perf_counter()
        reply, wkc = self._frame(fr.LRW, 0, bytes(iomap))
        rtt = time.perf_counter() - start
        self._step_applications()         # the firmware runs between two cycles
        trusted = wkc == self.expected_wkc
        inputs: dict[str, bytes | None] = {}
        for position, (_, _, in_len, _, in_log) in enumerate(self._layout):
            exp = keys.get(position)
            if exp is not None:
                inputs[exp.key] = reply[in_log:in_log + in_len] if trusted else None
        return ExchangeResult(wkc, self.expected_wkc, inputs, rtt)

    def maintain(self) -> list[RecoveryEvent]:
        """Slaves that stopped answering are 'lost'; a lost one that answers again, or one that
        dropped out of OP, is brought back to OP."""
        events = []
        for f in self._found:
            station = FIRST_STATION + f.position
            answered = self._frame(fr.FPRD, station | reg.AL_STATUS << 16, bytes(2))[1] > 0
            if not answered:
                if f.position not in self._down:
                    self._down.add(f.position)
                    events.append(RecoveryEvent(f.position, f.name, "lost"))
                continue
            state, code = self._al(station)
            if state == AlState.OP and f.position not in self._down:
                continue
            self._request(station, AlState.OP)
            if self._al(station)[0] == AlState.OP:
                self._down.discard(f.position)
                events.append(RecoveryEvent(f.position, f.name, "recovered"))
            else:
                self._down.add(f.position)
                events.append(RecoveryEvent(f.position, f.name, "failed", describe_al_status(code)))
        return events

    @property
    def degraded(self) -> bool:
        return bool(self._down)

    def slave(self, position: int) -> Any:
        """EEPROM access for slave `position` (eeprom_read / eeprom_write, as SOEM's)."""
        if not 0 <= position < len(self._found):
            raise IndexError(f"no slave {position + 1} on {self.iface} ({len(self._found)} found)")
        return SiiPort(self, FIRST_STATION + position)

    def close(self) -> None:
        if self.emulated is None:
            return
        try:
            self._frame(fr.BWR, reg.AL_CONTROL << 16, struct.pack("<H", AlState.INIT))
        finally:
            self.emulated.flush_eeproms()
            self._mapped = False


def _fmmu(logical: int, length: int, physical: int, kind: int) -> bytes:
    """FMMU entry: logical start, length, start/end bit, physical start, bit, type (1 read,
    2 write), enable."""
    return struct.pack("<IHBBHBBBBBB", logical, length, 0, 7, physical, 0, kind, 1, 0, 0, 0)
