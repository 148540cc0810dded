"""Transport-neutral EtherCAT bus interface (cf. python-can's `BusABC` and its interfaces).

A Bus owns one network interface and the segment behind it. Life cycle:

    bus = open_bus("pysoem", "eth0", BusConfig(period_s=0.001))
    bus.open()              # raw socket on the interface
    bus.config()            # enumerate, check against the YAML, map, watchdogs
    bus.state()             # AL state + status code of every slave
    bus.request_op()        # SAFEOP -> OP with state checks
    result = bus.exchange({"output_slave": b"...", "input_slave": b"..."})
    bus.maintain()          # after a failed exchange: find lost slaves, bring them back
    bus.close()

Process data are raw bytes here; cranecat.ethercat.io.EtherCatIO does the PDO codecs.
"""
from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field

from .segment import ExpectedSlave, FoundSlave, expected_segment


@dataclass(frozen=True)
class BusConfig:
    period_s: float = 0.010  # the seed's PLC task ran every 10 ms
    #: Process-data (SM) watchdog of slaves with outputs. The output slave goes neutral when it
    #: expires, so it bounds the time the valves keep the last command after the master stops.
    watchdog_ms: float = 50.0
    #: How long a state transition may take before it is reported as failed.
    state_timeout_s: float = 2.0
    check_sizes: bool = True
    check_identity: bool = True
    #: How long one cycle waits for its frame; None = automatic (see receive_timeout_us).
    receive_timeout_s: float | None = None
    #: Share of the period recovery work may take in one cycle (at least one action runs).
    recovery_budget: float = 0.5

    def __post_init__(self):
        if not 0.0002 <= self.period_s <= 1.0:
            raise ValueError(f"period {self.period_s * 1000:g} ms outside 0.2 .. 1000 ms")
        if self.watchdog_ms < 3 * self.period_s * 1000:
            raise ValueError(
                f"watchdog {self.watchdog_ms:g} ms must be at least 3 periods "
                f"({3 * self.period_s * 1000:g} ms) or it expires on ordinary jitter"
            )

    @property
    def receive_timeout_us(self) -> int:
        """Frame wait per cycle.

        Automatic: 20 ms or two periods, at most half the watchdog. A frame that comes back
        late (a loaded host, a Python emulator) then costs lateness, not a working-counter
        error; a frame that never returns is reported after this time. Staying under half the
        watchdog keeps the slaves' SM watchdog from expiring while the master waits.
        """
        if self.receive_timeout_s is not None:
            return int(self.receive_timeout_s * 1e6)
        auto_s = min(max(0.020, 2 * self.period_s), self.watchdog_ms / 2000.0)
        return int(auto_s * 1e6)

    @property
    def probe_timeout_us(self) -> int:
        """Frame wait while the segment is silent: half a period (at most the normal wait),
        so the cycle keeps its period while nothing answers."""
        return max(200, min(self.receive_timeout_us, int(self.period_s * 0.5e6)))


@dataclass
class SlaveStatus:
    position: int  # 0-based
    key: str | None
    name: str
    state: int
    al_status: int
    lost: bool = False


@dataclass
class ExchangeResult:
    """One process-data cycle."""

    wkc: int
    expected_wkc: int
    #: Input bytes per device key; None for a slave whose data are not valid this cycle.
    inputs: dict[str, bytes | None]
    rtt_s: float
    ok: bool = field(init=False)

    def __post_init__(self):
        self.ok = self.wkc == self.expected_wkc


@dataclass
class RecoveryEvent:
    """Something maintain() did or saw, for logs."""

    position: int  # 0-based; -1 for the whole segment ('silent', 'answers')
    name: str
    what: str  # 'lost', 'recovered', 'reconfigured', 'ack-error', 'op', 'silent', 'answers', ...
    detail: str = ""

    def __str__(self) -> str:
        extra = f": {self.detail}" if self.detail else ""
        who = "segment" if self.position < 0 else f"slave {self.position + 1} ({self.name})"
        return f"{who} {self.what}{extra}"


class Bus(ABC):
    """One EtherCAT segment behind one network interface."""

    def __init__(self, iface: str, config: BusConfig | None = None,
                 expected: list[ExpectedSlave] | None = None):
        self.iface = iface
        self.options = config or BusConfig()
        self._expected = expected   # None: esi/segment.yaml's order, read on first use

    # -- life cycle ------------------------------------------------------------------------
    @abstractmethod
    def open(self) -> None:
        """Open the interface (raises InterfaceError)."""

    @abstractmethod
    def scan(self) -> list[FoundSlave]:
        """Enumerate the slaves (config_init) without mapping or checking them."""

    @abstractmethod
    def config(self) -> list[FoundSlave]:
        """Enumerate, check identities, map PDOs, check sizes, arm watchdogs; ends in SAFEOP."""

    @abstractmethod
    def request_op(self) -> None:
        """SAFEOP -> OP for all slaves; raises StateError naming the slave and AL code."""

    @abstractmethod
    def state(self) -> list[SlaveStatus]:
        """Read every slave's AL state and status code from the bus."""

    @abstractmethod
    def exchange(self, outputs: Mapping[str, bytes]) -> ExchangeResult:
        """Write outputs, send one process-data frame, return inputs and working counter."""

    @abstractmethod
    def maintain(self) -> list[RecoveryEvent]:
        """Check states after a failed cycle and bring lost or dropped slaves back to OP."""

    @abstractmethod
    def close(self) -> None:
        """Drop to INIT (best effort) and close the interface."""

    # -- what `cranecat scan` and `eeprom` need beyond the cycle -----------------------------
    def map_pdos(self) -> list[FoundSlave]:
        """After scan(): map the process data (slaves go to SAFEOP); found slaves with sizes."""
        raise NotImplementedError(f"{type(self).__name__} cannot map PDOs on its own")

    def slave(self, position: int):
        """SII EEPROM access of slave `position` (0-based): an object with SOEM's primitives
        eeprom_read(word) -> 4 bytes and eeprom_write(word, 2 bytes)."""
        raise NotImplementedError(f"{type(self).__name__} has no EEPROM access")

    # -- queries ---------------------------------------------------------------------------
    @property
    def expected(self) -> list[ExpectedSlave]:
        """The YAML's devices in bus order."""
        if self._expected is None:
            self._expected = expected_segment()
        return self._expected

    @property
    def degraded(self) -> bool:
        """True while any slave is known to be out of OP (maintain() keeps working on it)."""
        return False

    def __enter__(self):
        self.open()
        return self

    def __exit__(self, *exc):
        self.close()
        return False


#: interface name -> "module:Class", imported on demand (python-can style).
INTERFACES = {
    "pysoem": "cranecat.ethercat.pysoem_bus:PysoemBus",            # SOEM on a network interface
    "inprocess": "cranecat.sandbox.inprocess_bus:InProcessBus",   # the emulated segment, this process
}


def open_bus(interface: str, iface: str, config: BusConfig | None = None, **kwargs) -> Bus:
    """Create (not yet open) the Bus implementation registered as `interface`."""
    try:
        target = INTERFACES[interface]
    except KeyError:
        raise ValueError(f"unknown bus interface {interface!r}; known: {', '.join(INTERFACES)}") from None
    module_name, class_name = target.split(":")
    cls = getattr(importlib.import_module(module_name), class_name)
    return cls(iface, config, **kwargs)
