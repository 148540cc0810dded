"""Bus implementation on SOEM through pysoem."""
from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

from .bus import Bus, BusConfig, ExchangeResult, RecoveryEvent, SlaveStatus
from .errors import InterfaceError, NoSlavesError, NotConfiguredError, StateError
from .recovery import SlaveSupervisor
from .rxqueue import SoemSocket
from .segment import ExpectedSlave, FoundSlave, check_identities, check_sizes
from .states import AlState, describe_al_status, state_name

STATE_POLL_US = 50_000
EC_NOFRAME = -1  # SOEM: no frame came back


def _import_pysoem():
    try:
        import pysoem
    except ImportError as exc:  # pragma: no cover - pysoem is a hard dependency
        raise InterfaceError(f"pysoem is not installed ({exc})") from exc
    return pysoem


def wkc_contribution(input_bytes: int, output_bytes: int) -> int:
    """Working-counter share of one slave in SOEM's LRW: +1 read, +2 write."""
    return (1 if input_bytes else 0) + (2 if output_bytes else 0)


class PysoemBus(Bus):
    """SOEM master on one interface. Not thread-safe: one thread drives it."""

    def __init__(self, iface: str, config: BusConfig | None = None,
                 expected: list[ExpectedSlave] | None = None, netns: str | None = None):
        super().__init__(iface, config, expected)
        self.netns = netns  # open the raw socket inside this network namespace
        self._pysoem = _import_pysoem()
        self._master: Any = None          # pysoem.Master once open()
        self._found: list[FoundSlave] = []
        self._mapped = False
        self._supervisor: SlaveSupervisor | None = None
        self._key_by_position: dict[int, str] = {}
        self._rxq = SoemSocket(None)
        self._last_wkc = 0
        #: Process-data replies that answered another (older) frame, discarded.
        self.foreign_replies = 0

    # -- queries ---------------------------------------------------------------------------
    @property
    def master(self):
        """The pysoem Master (for EEPROM access and diagnostics)."""
        if self._master is None:
            raise NotConfiguredError("bus is not open")
        return self._master

    @property
    def found(self) -> list[FoundSlave]:
        return list(self._found)

    @property
    def expected_wkc(self) -> int:
        return int(self.master.expected_wkc)

    def slave(self, position: int):
        """pysoem CdefSlave at 0-based `position`."""
        slaves = self.master.slaves or []
        if not 0 <= position < len(slaves):
            raise IndexError(f"no slave {position + 1} on {self.iface} ({len(slaves)} found)")
        return slaves[position]

    # -- life cycle ------------------------------------------------------------------------
    def open(self) -> None:
        master = self._pysoem.Master()
        try:
            with SoemSocket.attach() as soem_socket:
                if self.netns:
                    from cranecat.netns import entered

                    # The socket keeps its namespace after we switch back.
                    with entered(self.netns):
                        master.open(self.iface)
                else:
                    master.open(self.iface)
            self._rxq = soem_socket()
        except ConnectionError as exc:
            raise InterfaceError(
                f"cannot open {self.iface!r}: {exc} (the interface must exist and SOEM needs "
                "root or CAP_NET_RAW for its raw socket)"
            ) from exc
        self._master = master

    @property
    def stale_frames(self) -> int:
        """Frames discarded because they arrived after their request was given up."""
        return self._rxq.stale_frames

    def scan(self) -> list[FoundSlave]:
        master = self.master
        self._rxq.drain()
        count = master.config_init()
        if count <= 0:
            raise NoSlavesError(f"no EtherCAT slave answers on {self.iface}")
        self._mapped = False
        self._found = [self._found_slave(i, s) for i, s in enumerate(master.slaves)]
        return list(self._found)

    def _found_slave(self, position: int, slave, mapped: bool = False) -> FoundSlave:
        return FoundSlave(
            position=position,
            name=slave.name,
            vendor_id=slave.man,
            product_code=slave.id,
            revision=slave.rev,
            state=slave.state,
            al_status=slave.al_status,
            input_bytes=len(slave.input) if mapped else None,
            output_bytes=len(slave.output) if mapped else None,
        )

    def config(self) -> list[FoundSlave]:
        found = self.scan()
        expected = self.expected
        if self.options.check_identity:
            check_identities(expected, found)
        master = self.master
        try:
            self.map_pdos()
        except Exception as exc:
            if not type(exc).__module__.startswith("pysoem"):
                raise
            # e.g. WkcError: a frame lost while SOEM configures; one line, not a traceback.
            raise StateError(f"configuring the slaves on {self.iface} failed: {type(exc).__name__} "
                             f"{getattr(exc, 'message', '') or exc}".rstrip()) from exc
        if self.options.check_sizes:
            check_sizes(expected, self._found)
        self.wait_for_state(AlState.SAFEOP)
        self._mapped = True
        self._key_by_position = {e.position: e.key for e in expected}
        self._supervisor = SlaveSupervisor(
            master, [s.name for s in self._found], retry_interval_s=max(self.options.period_s, 0.02),
            budget_s=self.options.period_s * self.options.recovery_budget,
            before_transaction=self._rxq.drain)
        return list(self._found)

    def map_pdos(self) -> list[FoundSlave]:
        """config_map (slaves go to SAFEOP) with watchdogs armed; found slaves with sizes and states."""
        master = self.master
        for slave in master.slaves:
            # Runs in PREOP->SAFEOP, also when recovery re-configures the slave later.
            slave.setup_func = self._arm_watchdog
        master.config_map()
        master.read_state()
        self._found = [self._found_slave(i, s, mapped=True) for i, s in enumerate(master.slaves)]
        return list(self._found)

    def _arm_watchdog(self, slave) -> None:
        # Output sizes are not known yet inside the hook, so the YAML decides.
        if self._has_outputs(slave):
            slave.set_watchdog("processdata", self.options.watchdog_ms)

    def _has_outputs(self, slave) -> bool:
        for exp in self.expected:
            if exp.name == slave.name:
                return exp.output_bytes > 0
        return True

    def watchdog_ms(self, position: int) -> float:
        """The process-data watchdog time as the slave holds it."""
        return float(self.slave(position).get_watchdog("processdata"))

    def request_op(self) -> None:
        if not self._mapped:
            raise NotConfiguredError("config() must run before request_op()")
        master = self.master
        master.state = AlState.OP
        # Valid outputs before the request: slaves check SM0 data in SAFEOP->OP.
        self._send_receive()
        master.write_state()
        deadline = time.monotonic() + self.options.state_timeout_s
        while time.monotonic() < deadline:
            self._send_receive()
            if master.state_check(AlState.OP, STATE_POLL_US) == AlState.OP:
                return
        raise self._state_error(AlState.OP)

    def _send_receive(self) -> int:
        self._rxq.drain()
        self._master.send_processdata()
        return self._master.receive_processdata(self.options.receive_timeout_us)

    def wait_for_state(self, wanted: int) -> None:
        """Block until all slaves report `wanted`; StateError names the others and their AL codes."""
        master = self.master
        deadline = time.monotonic() + self.options.state_timeout_s
        while time.monotonic() < deadline:
            if master.state_check(wanted, STATE_POLL_US) == wanted:
                return
        raise self._state_error(wanted)

    def _state_error(self, wanted: int) -> StateError:
        self.master.read_state()
        lines = []
        first = None
        for pos, slave in enumerate(self.master.slaves):
            if slave.state != wanted:
                first = first if first is not None else (pos, slave.al_status)
                lines.append(
                    f"slave {pos + 1} ({slave.name}) is in {state_name(slave.state)}, "
                    f"AL status {describe_al_status(slave.al_status)}"
                )
        text = "; ".join(lines) or "state check timed out"
        return StateError(f"cannot reach {state_name(wanted)}: {text}",
                          first[0] if first else None, first[1] if first else None)

    def state(self) -> list[SlaveStatus]:
        master = self.master
        self._rxq.drain()
        master.read_state()
        lost = self._supervisor.lost if self._supervisor else set()
        return [
            SlaveStatus(pos, self._key_by_position.get(pos), s.name, s.state, s.al_status, pos in lost)
            for pos, s in enumerate(master.slaves)
        ]

    def exchange(self, outputs: Mapping[str, bytes]) -> ExchangeResult:
        if not self._mapped:
            raise NotConfiguredError("config() and request_op() must run before exchange()")
        master = self._master
        written = []
        for exp in self.expected:
            data = outputs.get(exp.key)
            if data is None:
                continue
            if len(data) != exp.output_bytes:
                raise ValueError(f"{exp.key}: {len(data)} output bytes, mapped {exp.output_bytes}")
            master.slaves[exp.position].output = data
            written.append((exp.position, bytes(data)))
        # A lost frame or two may be late ones: they still get the full wait.
        silent = self._supervisor is not None and self._supervisor.declared_silent
        timeout_us = self.options.probe_timeout_us if silent else self.options.receive_timeout_us
        self._rxq.drain()  # anything queued now answers an older request
        start = time.perf_counter()
        master.send_processdata()
        wkc = master.receive_processdata(timeout_us)
        rtt = time.perf_counter() - start
        if wkc >= 0 and not self._echo_matches(written):
            self.foreign_replies += 1
            wkc = EC_NOFRAME
        self._last_wkc = wkc
        if wkc >= 0 and self._supervisor is not None:
            self._supervisor.frame_returned()
        return ExchangeResult(wkc, self.expected_wkc, self._valid_inputs(wkc), rtt)

    def _echo_matches(self, written: list[tuple[int, bytes]]) -> bool:
        """True when the reply SOEM took is the answer to this cycle's frame.

        The LRW comes back with the output bytes as sent (slaves only read them) and SOEM
        copies the whole datagram into the IOmap, so the outputs read back equal this cycle's
        only for its own reply; the heartbeat makes every cycle's outputs unique. A reply to an
        older frame that happened to carry the same index fails here and counts as lost.
        """
        slaves = self._master.slaves
        return all(bytes(slaves[pos].output) == data for pos, data in written)

    def _valid_inputs(self, wkc: int) -> dict[str, bytes | None]:
        """Inputs of the slaves whose data the working counter vouches for.

        All slaves up: data valid only at the full expected count. With slaves known to be
        down, the others are valid when the counter reaches their share (a slave out of OP
        may still count, e.g. one in SAFEOP+ERROR; a lost one does not).
        """
        if wkc <= 0:
            return {e.key: None for e in self.expected}
        down = self._supervisor.down if self._supervisor else set()
        slaves = self._master.slaves
        share = sum(
            wkc_contribution(e.input_bytes, e.output_bytes) for e in self.expected if e.position not in down
        )
        trusted = share <= wkc <= self.expected_wkc if down else wkc == self.expected_wkc
        return {
            e.key: (slaves[e.position].input if trusted and e.position not in down else None)
            for e in self.expected
        }

    def maintain(self) -> list[RecoveryEvent]:
        if self._supervisor is None:
            raise NotConfiguredError("config() must run before maintain()")
        if self._last_wkc < 0:  # the frame did not come back: write nothing into the silence
            return self._supervisor.segment_silent()
        return self._supervisor.check()

    @property
    def degraded(self) -> bool:
        return bool(self._supervisor and self._supervisor.down)

    @property
    def silent(self) -> bool:
        """True while the process-data frame does not come back at all."""
        return bool(self._supervisor and self._supervisor.silent)

    def close(self) -> None:
        master, self._master = self._master, None
        if master is None:
            return
        try:
            if master.slaves:
                self._rxq.drain()
                master.state = AlState.INIT
                master.write_state()
        finally:
            self._mapped = False
            self._rxq.close()
            master.close()
