"""Bringing dropped or lost slaves back to OP while the cycle keeps running.

The decision table follows SOEM's own `ecatcheck` example — acknowledge an error in SAFEOP,
request OP from SAFEOP, re-configure a slave that fell back to INIT/PREOP, `recover` a slave
that does not answer — with three rules SOEM's example lacks:

* **Nothing is written into a silent segment.** When the cycle's own frame did not return,
  no state is read and no state change is sent: a request that vanishes into a stalled
  segment can be executed whenever the segment resumes (a queued "INIT" arriving after the
  slave is back in OP). The process-data frame keeps probing; its outputs are neutral.
* **A slave in INIT/PREOP is found again before it is re-configured.** A broadcast state read
  reports the segment's common state for every slave, also for one that restarted and no
  longer has its station address — `reconfig` then writes to an address nobody has. `recover`
  checks the address at the slave's position first (one datagram when it is right) and
  re-assigns it after an identity check when the ESC was power-cycled.
* **Implausible states are not acted on.** A state byte that is no AL state (0x0B, ...) is a
  reply that belonged to another request; it is reported and read again next time.

Works on any object with pysoem's Master/CdefSlave interface, so it is testable without a
network. Work per `check` stops once `budget_s` is spent (at least one action per call), so
one call costs the cycle a bounded time while slaves come back.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Sequence

from .bus import RecoveryEvent
from .states import ACK_FLAG, ERROR_FLAG, STATE_MASK, AlState, describe_al_status, state_name

# SOEM per-datagram timeouts (us) for the recovery primitives: a lost slave must not stall the cycle.
RECOVER_TIMEOUT_US = 2000
RECONFIG_TIMEOUT_US = 2000

_AL_STATES = frozenset(int(s) for s in AlState)
SEGMENT = -1  # RecoveryEvent position of segment-wide events
#: Consecutive lost frames after which the segment counts as silent (all slaves down). One or
#: two lost frames are late frames on a loaded host (the receive window covers them, and the
#: slaves' 50 ms watchdog has not expired yet); three are a fault.
SILENT_AFTER_LOST = 3


def plausible_state(raw: int) -> bool:
    """True for an AL state byte a slave can report: a defined state, optionally +ERROR."""
    return 0 <= raw <= 0xFF and raw & ~(STATE_MASK | ERROR_FLAG) == 0 and (raw & STATE_MASK) in _AL_STATES


class SlaveSupervisor:
    """Per-slave lost / down bookkeeping on top of a pysoem-like master."""

    def __init__(self, master, names: Sequence[str], retry_interval_s: float = 0.02,
                 clock: Callable[[], float] = time.monotonic, budget_s: float = 0.005,
                 before_transaction: Callable[[], object] = lambda: None):
        self._master = master
        self._names = list(names)
        self._retry_interval_s = retry_interval_s
        self._clock = clock
        self._budget_s = budget_s
        self._before = before_transaction
        self._next_try = [0.0] * len(self._names)
        #: Positions (0-based) that are not known to be in OP; their process data are invalid.
        self.down: set[int] = set()
        self.lost: set[int] = set()
        #: True while the cycle's frame does not come back at all.
        self.silent = False
        self._lost_frames = 0

    def _event(self, pos: int, what: str, detail: str = "") -> RecoveryEvent:
        if pos == SEGMENT:
            return RecoveryEvent(SEGMENT, "segment", what, detail)
        return RecoveryEvent(pos, self._names[pos] if pos < len(self._names) else "?", what, detail)

    def segment_silent(self) -> list[RecoveryEvent]:
        """The cycle's frame did not return: nothing is sent but the next probe; from the
        SILENT_AFTER_LOST-th lost frame in a row on every slave counts as down."""
        self.silent = True
        self._lost_frames += 1
        if self._lost_frames != SILENT_AFTER_LOST:
            return []
        self.down.update(range(len(self._names)))
        return [self._event(SEGMENT, "silent", "no frame returns; recovery waits for an answer")]

    @property
    def declared_silent(self) -> bool:
        """Silent for SILENT_AFTER_LOST frames or more: the slaves count as down."""
        return self.silent and self._lost_frames >= SILENT_AFTER_LOST

    def frame_returned(self) -> None:
        """A cycle's frame came back. After a lost frame or two nothing else is needed; a
        silent segment stays `silent` until check() has read the states."""
        if self.silent and self._lost_frames < SILENT_AFTER_LOST:
            self.silent = False
            self._lost_frames = 0

    def check(self) -> list[RecoveryEvent]:
        """Read all states once and act on each slave not in OP. Returns what happened."""
        events: list[RecoveryEvent] = []
        if self.silent:
            if self._lost_frames >= SILENT_AFTER_LOST:
                events.append(self._event(SEGMENT, "answers", "frames return again"))
            self.silent = False
            self._lost_frames = 0
        self._before()
        self._master.read_state()
        start = now = self._clock()
        acted = False
        for pos, slave in enumerate(self._master.slaves):
            state = slave.state
            if not plausible_state(state):
                self.down.add(pos)
                events.append(self._event(pos, "implausible", f"state byte 0x{state:02X} ignored, read again"))
                continue
            if state == AlState.OP:
                if pos in self.down:
                    self.down.discard(pos)
                    self.lost.discard(pos)
                    slave.is_lost = False
                    events.append(self._event(pos, "op", "back in OP"))
                continue
            if pos not in self.down:
                events.append(self._event(pos, "dropped", f"state {state_name(state)}, AL status "
                                          f"{describe_al_status(slave.al_status)}"))
            self.down.add(pos)
            if now < self._next_try[pos] or (acted and now - start >= self._budget_s):
                continue
            self._next_try[pos] = now + self._retry_interval_s
            self._before()
            events.extend(self._act(pos, slave, state))
            acted = True
            now = self._clock()
        return events

    def _act(self, pos: int, slave, state: int) -> list[RecoveryEvent]:
        events = []
        if state == (AlState.SAFEOP | ERROR_FLAG):
            # Typically the SM watchdog (0x001B) after missed cycles: acknowledge, OP comes next.
            slave.state = AlState.SAFEOP | ACK_FLAG
            slave.write_state()
            events.append(self._event(pos, "ack-error", describe_al_status(slave.al_status)))
        elif state == AlState.SAFEOP:
            slave.state = AlState.OP
            slave.write_state()
            events.append(self._event(pos, "request-op"))
        elif state > AlState.NONE:
            # INIT/PREOP/BOOT (or an error there): make sure the slave at this position has its
            # address, then redo SM/FMMU setup and the PREOP->SAFEOP hook (re-arms the watchdog).
            if slave.recover(RECOVER_TIMEOUT_US) <= 0:
                events.append(self._event(pos, "not-found", f"reported {state_name(state)}, "
                                          "but no matching slave answers at its position"))
                self._mark_lost(pos, slave, events)
                return events
            reached = slave.reconfig(RECONFIG_TIMEOUT_US)
            if reached:
                self._mark_found(pos, slave, events, f"answers in {state_name(state)}")
            events.append(self._event(pos, "reconfigured", f"now {state_name(reached)}"))
            return events
        else:
            self._mark_lost(pos, slave, events)
            if slave.recover(RECOVER_TIMEOUT_US) > 0:
                slave.is_lost = False
                self.lost.discard(pos)
                events.append(self._event(pos, "recovered", "answers again"))
            return events
        self._mark_found(pos, slave, events, f"answers in {state_name(state)}")
        return events

    def _mark_lost(self, pos: int, slave, events: list[RecoveryEvent]) -> None:
        if pos not in self.lost:
            self.lost.add(pos)
            slave.is_lost = True
            events.append(self._event(pos, "lost", "does not answer"))

    def _mark_found(self, pos: int, slave, events: list[RecoveryEvent], detail: str) -> None:
        if pos in self.lost:
            slave.is_lost = False
            self.lost.discard(pos)
            events.append(self._event(pos, "found", detail))
