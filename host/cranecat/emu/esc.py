"""One emulated EtherCAT slave controller (LAN9252 personality) and its PDI side.

The master-facing API is physical access (`phys_read` / `phys_write`, already addressed)
and logical access through the FMMUs (`logical`); addressing modes and working counters
live in cranecat.emu.segment. `refresh(now)` brings time-driven registers (EEPROM busy,
watchdog, DC system time, DL status) up to date and is called once per frame.
"""
from __future__ import annotations

import struct
from typing import Callable

from . import al as al_mod
from . import registers as reg
from .eeprom import EepromTiming, SiiInterface
from .fmmu import TYPE_READ, TYPE_WRITE, Fmmu, copy_bits
from cranecat.esi.sii import SiiImage, header_crc_ok

from .sii import SM_TYPE_INPUTS, SM_TYPE_OUTPUTS, EepromImage, ProcessDataSm, process_data_sm, read_sii
from .syncmanager import STATUS_MAILBOX_FULL, SmConfig, SyncManager
from .watchdog import ProcessDataWatchdog, watchdog_period_s

CMD_LRD, CMD_LWR, CMD_LRW = 10, 11, 12

# DL status 0x0110 bits
DL_PDI_OPERATIONAL = 0x0001
DL_PDI_WATCHDOG_OK = 0x0002
DL_ENHANCED_LINK_DETECTION = 0x0004
DL_LINK_PORT0, DL_LINK_PORT1 = 0x0010, 0x0020
DL_LOOP_PORT0, DL_COMM_PORT0 = 0x0100, 0x0200
DL_LOOP_PORT1, DL_COMM_PORT1 = 0x0400, 0x0800
DL_LOOP_PORT2, DL_LOOP_PORT3 = 0x1000, 0x4000      # not implemented ports show "closed"

ESC_CONFIG_ENHANCED_LINK = 0x02        # 0x0141 bit 1

# Where the EEPROM config area words 0-4 land at power-on / reload.
_CONFIG_AREA_TARGETS = ((0, reg.PDI_CONTROL), (1, reg.PDI_CONFIG), (2, reg.DC_SYNC_PULSE_LENGTH),
                        (3, reg.PDI_CONFIG_EXT), (4, reg.STATION_ALIAS))
# SAFEOP->OP waits this long for the first complete output buffer before refusing.
SAFEOP_TO_OP_TIMEOUT_S = 2.0
# Port-to-port forwarding delay used for DC receive-time latching (LAN9252 MII, ~ 300 ns).
_FORWARD_DELAY_NS = 300


def _overlaps(start: int, end: int, lo: int, hi: int) -> bool:
    return start < hi and end > lo


class Esc:
    def __init__(self, key: str, image: EepromImage, *, strict: bool = False,
                 clock: Callable[[], float], eeprom_timing: EepromTiming = EepromTiming()):
        self.key = key
        self.image = image
        self.clock = clock
        self.mem = bytearray(reg.MEMORY_SIZE)
        self.al = al_mod.AlStateMachine(strict, self._check_transition)
        self.eeprom = SiiInterface(self.mem, image, self._load_config_area, eeprom_timing)
        self.watchdog = ProcessDataWatchdog()
        self.sms: list[SyncManager | None] = [None] * reg.LAN9252_SMS
        self.active_sms: list[SyncManager] = []
        self.fmmus: list[Fmmu] = []
        self.downstream_link = False       # port 1 cabled to the next slave (set by the segment)
        self._take_sii(bytes(image.data))
        self.config_ok = False
        self._outputs_since_safeop = False
        self._op_deadline_s = 0.0
        self._reset_progress = 0
        self._t0 = clock()
        self.power_on()

    # ---------------------------------------------------------------- lifecycle ------
    def power_on(self) -> None:
        """Power cycle: registers to reset values, EEPROM config area reloaded, INIT."""
        self.mem[:] = bytes(len(self.mem))
        for address, value in reg.power_on_values().items():
            self.mem[address:address + len(value)] = value
        self.eeprom.power_on()
        self.al.reset()
        self.watchdog.reset()
        self.sms = [None] * reg.LAN9252_SMS
        self.active_sms = []
        self.fmmus = []
        self.output_sm_deactivated = False
        self._t0 = self.clock()
        self._publish_al()
        self.refresh(self.clock())

    def _load_config_area(self) -> bool:
        data = self.image.data
        self.config_ok = header_crc_ok(bytes(data))
        if self.config_ok:
            for word, address in _CONFIG_AREA_TARGETS:
                self.mem[address:address + 2] = data[word * 2: word * 2 + 2]
            self._take_sii(bytes(data))      # what the firmware reads at boot
        return self.config_ok

    def _take_sii(self, data: bytes) -> None:
        self.sii: SiiImage = read_sii(data)
        self.sii_outputs: ProcessDataSm | None = process_data_sm(self.sii, SM_TYPE_OUTPUTS)
        self.sii_inputs: ProcessDataSm | None = process_data_sm(self.sii, SM_TYPE_INPUTS)

    # ---------------------------------------------------------------- addressing -----
    @property
    def station_address(self) -> int:
        return self.mem[reg.STATION_ADDRESS] | self.mem[reg.STATION_ADDRESS + 1] << 8

    def answers_configured_address(self, address: int) -> bool:
        if address == self.station_address:
            return True
        alias_enabled = self.mem[reg.DL_CONTROL_ALIAS] & 0x01
        return bool(alias_enabled) and address == (self.mem[reg.STATION_ALIAS] | self.mem[reg.STATION_ALIAS + 1] << 8)

    # ---------------------------------------------------------------- physical -------
    def phys_read(self, address: int, length: int) -> bytearray | None:
        """Memory as the master reads it; None when a SyncManager refuses the access."""
        out = bytearray(self.mem[address:address + length])
        if len(out) < length:
            out.extend(bytes(length - len(out)))      # beyond 0xFFFF: reads as zero
        for sm in self.active_sms:
            if sm.overlaps(address, length):
                chunk = sm.ecat_read(address, length)
                if chunk is None:
                    return None
                lo = max(address, sm.config.start) - address
                out[lo:lo + len(chunk)] = chunk
                self.mem[reg.SM_BASE + reg.SM_SIZE * sm.index + 5] = sm.status
        return out

    def phys_write(self, address: int, data: bytes | bytearray | memoryview) -> bool:
        """Apply a master write; False when a SyncManager refused it (no WKC)."""
        end = address + len(data)
        if address < reg.REGISTER_AREA_SIZE:
            self._write_registers(address, data[:reg.REGISTER_AREA_SIZE - address])
        if end > reg.PROCESS_RAM_START:
            ram_start = max(address, reg.PROCESS_RAM_START)
            ram_end = min(end, reg.MEMORY_SIZE)              # beyond 0xFFFF: writes vanish
            self.mem[ram_start:ram_end] = data[ram_start - address:ram_end - address]
        # An SM may also sit in the register area (ET1200 digital outputs at 0x0F00).
        accepted = True
        for sm in self.active_sms:
            if sm.overlaps(address, len(data)):
                if self.output_sm_deactivated and sm.config.ecat_writes and not sm.config.mailbox:
                    accepted = False
                    continue
                ok, completed = sm.ecat_write(address, data)
                accepted &= ok
                if completed and sm.config.triggers_watchdog:
                    self.watchdog.trigger(self.clock())
                if completed and sm.config.ecat_writes:
                    self._outputs_arrived()
                self.mem[reg.SM_BASE + reg.SM_SIZE * sm.index + 5] = sm.status
        return accepted

    def _peek_for_write(self, address: int, length: int) -> bytearray:
        """What a bit-wise write modifies: RAM, or the writer's buffer inside an SM."""
        out = bytearray(self.mem[address:address + length])
        for sm in self.active_sms:
            if sm.overlaps(address, length) and sm.config.ecat_writes:
                lo = max(address, sm.config.start) - address
                chunk = sm.ecat_peek(address, length)
                out[lo:lo + len(chunk)] = chunk
        return out

    def _write_registers(self, address: int, data) -> None:
        mem, mask = self.mem, reg.WRITE_MASK
        for offset, value in enumerate(data):
            bits = mask[address + offset]
            if bits:
                mem[address + offset] = (mem[address + offset] & ~bits) | (value & bits)
        self._after_register_write(address, address + len(data))

    def _after_register_write(self, start: int, end: int) -> None:
        now = self.clock()
        if _overlaps(start, end, reg.AL_CONTROL, reg.AL_CONTROL + 2):
            self.al.request(struct.unpack_from("<H", self.mem, reg.AL_CONTROL)[0])
            if not self.al.al.error:
                self.output_sm_deactivated = False
            self._publish_al()
        if _overlaps(start, end, reg.RX_ERROR_COUNTERS, reg.RX_ERROR_COUNTERS_END):
            self.mem[reg.RX_ERROR_COUNTERS:reg.RX_ERROR_COUNTERS_END] = bytes(
                reg.RX_ERROR_COUNTERS_END - reg.RX_ERROR_COUNTERS)
        if _overlaps(start, end, reg.WD_COUNTER_PD, reg.WD_COUNTER_PD + 2):
            self.watchdog.expiry_count = 0
            self.mem[reg.WD_COUNTER_PD:reg.WD_COUNTER_PD + 2] = b"\x00\x00"
        if _overlaps(start, end, reg.EEPROM_CONFIG, reg.EEPROM_CONFIG + 1):
            if self.mem[reg.EEPROM_CONFIG] & 0x02:        # force ECAT access: PDI loses it
                self.mem[reg.EEPROM_PDI_ACCESS] = 0
        if _overlaps(start, end, reg.EEPROM_CONTROL, reg.EEPROM_CONTROL + 2):
            written = struct.unpack_from("<H", self.mem, reg.EEPROM_CONTROL)[0]
            self.eeprom.on_control_write(written, now)
        if _overlaps(start, end, reg.FMMU_BASE, reg.FMMU_BASE + reg.FMMU_SIZE * reg.LAN9252_FMMUS):
            self._rebuild_fmmus()
        if _overlaps(start, end, reg.SM_BASE, reg.SM_BASE + reg.SM_SIZE * reg.LAN9252_SMS):
            self._rebuild_sms()
        if _overlaps(start, end, reg.DC_RECEIVE_TIME_PORT0, reg.DC_RECEIVE_TIME_PORT0 + 4):
            self._latch_receive_times(now)
        if _overlaps(start, end, reg.DC_SYSTEM_TIME, reg.DC_SYSTEM_TIME + 8):
            self._compare_system_time(now)
        if _overlaps(start, end, reg.ESC_RESET, reg.ESC_RESET + 1):
            self._esc_reset_step(self.mem[reg.ESC_RESET])

    def _esc_reset_step(self, value: int) -> None:
        """0x0040: 'R', 'E', 'S' written in a row resets the ESC (any other value restarts)."""
        expected = reg.ESC_RESET_SEQUENCE[self._reset_progress]
        if value == expected:
            self._reset_progress += 1
        else:
            self._reset_progress = 1 if value == reg.ESC_RESET_SEQUENCE[0] else 0
        self.mem[reg.ESC_RESET] = self._reset_progress
        if self._reset_progress == len(reg.ESC_RESET_SEQUENCE):
            self._reset_progress = 0
            self.power_on()

    def _rebuild_fmmus(self) -> None:
        fmmus = []
        for n in range(reg.LAN9252_FMMUS):
            base = reg.FMMU_BASE + reg.FMMU_SIZE * n
            fmmu = Fmmu.from_registers(n, bytes(self.mem[base:base + reg.FMMU_SIZE]))
            if fmmu is not None:
                fmmus.append(fmmu)
        self.fmmus = fmmus

    def _rebuild_sms(self) -> None:
        for n in range(reg.LAN9252_SMS):
            base = reg.SM_BASE + reg.SM_SIZE * n
            config = SmConfig.from_registers(bytes(self.mem[base:base + reg.SM_SIZE]))
            current = self.sms[n]
            if not config.enabled:
                self.sms[n] = None
                self.mem[base + 5] = 0
            elif current is None or current.config != config:
                sm = self.sms[n] = SyncManager(n, config)     # reconfigured: buffers start empty
                self.mem[base + 5] = sm.status
        self.active_sms = [sm for sm in self.sms if sm is not None]

    # ---------------------------------------------------------------- logical --------
    def logical(self, command: int, address: int, data: bytearray) -> int:
        """LRD/LWR/LRW through the FMMUs; modifies `data` for reads; returns the WKC increment."""
        incoming = bytes(data) if command == CMD_LRW else data
        read_done = write_done = False
        for fmmu in self.fmmus:
            window = fmmu.window(address, len(data))
            if window is None:
                continue
            p_lo, p_hi = window.physical_byte_range
            if fmmu.type & TYPE_WRITE and command != CMD_LRD:
                if window.byte_aligned:
                    d_lo, d_hi = window.datagram_byte_range
                    write_done |= self.phys_write(p_lo, incoming[d_lo:d_hi])
                else:
                    target = self._peek_for_write(p_lo, p_hi - p_lo)
                    copy_bits(incoming, window.datagram_bit, target, window.physical_bit - p_lo * 8, window.bits)
                    write_done |= self.phys_write(p_lo, target)
            if fmmu.type & TYPE_READ and command != CMD_LWR:
                chunk = self.phys_read(p_lo, p_hi - p_lo)
                if chunk is not None:
                    copy_bits(chunk, window.physical_bit - p_lo * 8, data, window.datagram_bit, window.bits)
                    read_done = True
        if command == CMD_LRW:
            return (1 if read_done else 0) + (2 if write_done else 0)
        return 1 if (read_done or write_done) else 0

    # ---------------------------------------------------------------- AL -------------
    def _publish_al(self) -> None:
        state = self.al.al
        struct.pack_into("<H", self.mem, reg.AL_STATUS, state.status_byte)
        struct.pack_into("<H", self.mem, reg.AL_STATUS_CODE, state.code)

    def _outputs_arrived(self) -> None:
        self._outputs_since_safeop = True
        if self.al.pending_state is not None:
            self.al.complete_pending()
            self._publish_al()

    def _check_transition(self, current: int, requested: int) -> int:
        """Strict-mode checks: SM configuration against the SII on PREOP->SAFEOP; on
        SAFEOP->OP the slave waits (AL status stays SAFEOP) for the first outputs."""
        if (current, requested) == (al_mod.PREOP, al_mod.SAFEOP):
            for expected, code in ((self.sii_outputs, al_mod.INVALID_OUTPUT_CONFIGURATION),
                                   (self.sii_inputs, al_mod.INVALID_INPUT_CONFIGURATION)):
                if expected is None or expected.length == 0:
                    continue
                active = self.sms[expected.index] if expected.index < len(self.sms) else None
                if (active is None or active.config.start != expected.start
                        or active.config.length != expected.length
                        or (active.config.control & 0x0F) != (expected.control & 0x0F)):
                    return code
            self._outputs_since_safeop = False
        if (current, requested) == (al_mod.SAFEOP, al_mod.OP):
            if self.output_sm() is not None and not self._outputs_since_safeop:
                self._op_deadline_s = self.clock() + SAFEOP_TO_OP_TIMEOUT_S
                return al_mod.PENDING
        return al_mod.NO_ERROR

    # ---------------------------------------------------------------- time -----------
    def local_time_ns(self, now_s: float) -> int:
        return int((now_s - self._t0) * 1e9) & 0xFFFF_FFFF_FFFF_FFFF

    def _latch_receive_times(self, now_s: float) -> None:
        local = self.local_time_ns(now_s)
        struct.pack_into("<I", self.mem, reg.DC_RECEIVE_TIME_PORT0, local & 0xFFFFFFFF)
        port1 = (local + 2 * _FORWARD_DELAY_NS) if self.downstream_link else 0
        struct.pack_into("<I", self.mem, reg.DC_RECEIVE_TIME_PORT1, port1 & 0xFFFFFFFF)
        struct.pack_into("<Q", self.mem, reg.DC_RECEIVE_TIME_EPU, local)

    def _compare_system_time(self, now_s: float) -> None:
        """A master write of 0x0910 (DC drift compensation) is compared with the local copy
        of the system time; 0x092C gets |difference| with bit 31 = local copy smaller."""
        written, = struct.unpack_from("<I", self.mem, reg.DC_SYSTEM_TIME)
        offset, = struct.unpack_from("<Q", self.mem, reg.DC_SYSTEM_TIME_OFFSET)
        local = (self.local_time_ns(now_s) + offset) & 0xFFFFFFFF
        diff = (written - local) & 0xFFFFFFFF
        if diff & 0x80000000:                      # local copy is larger
            value = ((-diff) & 0x7FFFFFFF)
        else:
            value = min(diff, 0x7FFFFFFF) | 0x80000000
        struct.pack_into("<I", self.mem, reg.DC_SYSTEM_TIME_DIFF, value)

    def refresh(self, now_s: float) -> None:
        self.eeprom.refresh(now_s)
        if self.al.pending_state is not None and now_s >= self._op_deadline_s:
            self.al.fail_pending(al_mod.SYNC_MANAGER_WATCHDOG)     # no outputs arrived in time
            self._publish_al()
        self._update_watchdog(now_s)
        offset = struct.unpack_from("<Q", self.mem, reg.DC_SYSTEM_TIME_OFFSET)[0]
        struct.pack_into("<Q", self.mem, reg.DC_SYSTEM_TIME,
                         (self.local_time_ns(now_s) + offset) & 0xFFFF_FFFF_FFFF_FFFF)
        struct.pack_into("<H", self.mem, reg.DL_STATUS, self.dl_status())

    def _update_watchdog(self, now_s: float) -> None:
        divider, = struct.unpack_from("<H", self.mem, reg.WD_DIVIDER)
        ticks, = struct.unpack_from("<H", self.mem, reg.WD_TIME_PD)
        armed = any(sm.config.triggers_watchdog and sm.config.ecat_writes for sm in self.active_sms)
        if self.watchdog.update(now_s, watchdog_period_s(divider, ticks), armed):
            was = self.al.al.state
            self.al.local_error(al_mod.SAFEOP, al_mod.SYNC_MANAGER_WATCHDOG)
            if self.al.al.state != was:
                # The slave stack deactivates the output SM (PDI control 0x0807 + 8n bit 0) on
                # its way down: master writes are refused and no longer count in the WKC
                # until the error is acknowledged (ETG.1000.6).
                self.output_sm_deactivated = True
            self._publish_al()
        self.mem[reg.WD_STATUS_PD] = 1 if self.watchdog.status_ok else 0
        self.mem[reg.WD_COUNTER_PD] = self.watchdog.expiry_count

    @property
    def port1_loop_setting(self) -> int:
        """DL control 0x0101 bits 2-3: 0 auto, 1 auto-close, 2 always open, 3 always closed."""
        return (self.mem[reg.DL_CONTROL + 1] >> 2) & 0x03

    @property
    def forwards_downstream(self) -> bool:
        return self.downstream_link and self.port1_loop_setting != 0x03

    def dl_status(self) -> int:
        status = DL_LINK_PORT0 | DL_COMM_PORT0 | DL_LOOP_PORT2 | DL_LOOP_PORT3 | DL_PDI_WATCHDOG_OK
        if self.config_ok:
            status |= DL_PDI_OPERATIONAL
        if self.mem[reg.ESC_CONFIG] & ESC_CONFIG_ENHANCED_LINK:
            status |= DL_ENHANCED_LINK_DETECTION
        if self.downstream_link:
            status |= DL_LINK_PORT1 | DL_COMM_PORT1
        if not self.forwards_downstream and self.port1_loop_setting != 0x02:
            status |= DL_LOOP_PORT1          # closed: manually, or automatically without link
        return status

    # ---------------------------------------------------------------- PDI side -------
    def output_sm(self) -> SyncManager | None:
        return next((sm for sm in self.active_sms if sm.config.ecat_writes and not sm.config.mailbox), None)

    def input_sm(self) -> SyncManager | None:
        return next((sm for sm in self.active_sms if not sm.config.ecat_writes and not sm.config.mailbox), None)

    @property
    def al_state(self) -> int:
        return self.al.al.state

    @property
    def operational(self) -> bool:
        return self.al.al.state == al_mod.OP

    def pdi_read_outputs(self) -> bytes | None:
        sm = self.output_sm()
        return sm.pdi_read() if sm is not None else None

    def pdi_write_inputs(self, data: bytes) -> None:
        sm = self.input_sm()
        if sm is not None:
            sm.pdi_write(data)
            self.mem[reg.SM_BASE + reg.SM_SIZE * sm.index + 5] = sm.status
            return
        expected = self.sii_inputs
        if expected is not None:                       # SM not configured yet: plain RAM
            self.mem[expected.start:expected.start + len(data)] = data

    def _mailbox_sm(self, master_writes: bool) -> SyncManager | None:
        return next((sm for sm in self.active_sms
                     if sm.config.mailbox and sm.config.ecat_writes == master_writes), None)

    def pdi_read_mailbox(self) -> bytes | None:
        """A complete request the master wrote into the mailbox-out SM (SM0); None if none."""
        sm = self._mailbox_sm(True)
        if sm is None or not sm.status & STATUS_MAILBOX_FULL:
            return None
        data = sm.pdi_read()
        self.mem[reg.SM_BASE + reg.SM_SIZE * sm.index + 5] = sm.status
        return data

    def pdi_write_mailbox(self, data: bytes) -> bool:
        """Put a response into the mailbox-in SM (SM1); False while the master has not read the last one."""
        sm = self._mailbox_sm(False)
        if sm is None or sm.status & STATUS_MAILBOX_FULL or len(data) > sm.config.length:
            return False
        sm.pdi_write(data)
        self.mem[reg.SM_BASE + reg.SM_SIZE * sm.index + 5] = sm.status
        return True

    @property
    def mailbox_in_size(self) -> int:
        sm = self._mailbox_sm(False)
        return sm.config.length if sm is not None else 0

    @property
    def output_size(self) -> int:
        return self.sii_outputs.length if self.sii_outputs else 0

    @property
    def input_size(self) -> int:
        return self.sii_inputs.length if self.sii_inputs else 0
