"""One diag session: a SerialLink feeding a Monitor (and optionally a Recorder)."""
from __future__ import annotations

import time
from typing import Callable

from .link import PROBE_BAUDS, SerialLink, open_port, probe_baud
from .monitor import Monitor
from .recorder import Recorder

# An ID line this early after slave boot means the slave reset when the port opened.
BOOT_ID_MS = 5000


class DiagSession:
    def __init__(self, link: SerialLink, monitor: Monitor | None = None,
                 recorder: Recorder | None = None, requests: tuple[str, ...] = (),
                 clock: Callable[[], float] = time.monotonic):
        self.link = link
        self.monitor = monitor if monitor is not None else Monitor(clock=clock)
        self.recorder = recorder
        self.requests = tuple(requests)
        self.clock = clock
        self.probed: tuple[int, str] | None = None
        self.probe_done = False
        self._resent_after_boot = True
        link.on_state = self._on_state
        link.on_connect = self._on_connect
        self.monitor.listeners.append(self._on_line)
        if recorder is not None:
            recorder.attach(self.monitor)

    def _on_state(self, state: str, detail: str) -> None:
        self.monitor.connection_reset()
        if state == "disconnected":
            self.monitor.warn(f"disconnected: {detail}; reconnecting")
        if self.recorder is not None:
            self.recorder.note(state, {"detail": detail})

    def _on_connect(self, link: SerialLink) -> None:
        # Requests are sent on every connect, so settings such as the rate survive a replug.
        # Opening the port also resets an Arduino (DTR): whatever was sent while its
        # bootloader ran is lost, so the requests go out once more when the boot ID
        # line arrives (once per connect).
        self._resent_after_boot = False
        for req in self.requests:
            link.request(req)

    def _on_line(self, line, monitor) -> None:
        if line.tag == "ID" and not self._resent_after_boot:
            self._resent_after_boot = True
            if line.ms < BOOT_ID_MS:
                for req in self.requests:
                    if req != "ID":
                        self.link.request(req)

    def pump(self) -> int:
        """Read once and decode; returns the number of new lines."""
        data = self.link.read()
        if not data:
            return 0
        return len(self.monitor.feed(data, self.clock()))

    def wait_for(self, predicate: Callable[[Monitor], bool], timeout: float,
                 give_up: Callable[[Monitor], bool] | None = None) -> bool:
        """Pump until `predicate` holds or `timeout` passes (or `give_up` says waiting is
        pointless, e.g. to leave time for a baud probe)."""
        end = self.clock() + timeout
        while self.clock() < end:
            self.pump()
            if predicate(self.monitor):
                return True
            if give_up is not None and give_up(self.monitor):
                break
        return predicate(self.monitor)

    def probe(self, bauds=PROBE_BAUDS, listen_s: float = 1.5,
              deadline: float | None = None) -> tuple[int, str] | None:
        """Wrong-baud probe on the current device (closes and later reopens the link);
        finished by `deadline` (session clock) when given."""
        self.probe_done = True
        dev = self.link.device
        if dev is None:
            return None
        self.link.disconnect("probing baud rates")
        others = [b for b in bauds if b != self.link.baud] + [self.link.baud]
        self.probed = probe_baud(lambda b: open_port(dev, b, timeout=0.1), others, listen_s,
                                 clock=self.clock, deadline=deadline)
        if self.probed is not None:
            baud, kind = self.probed
            what = "cranecat diag lines" if kind == "diag" else "seed firmware output"
            self.monitor.warn(f"{dev} sends {what} at {baud} baud: run with --baud {baud}")
        else:
            self.monitor.warn(f"{dev}: no baud rate in {list(bauds)} gives readable lines")
        return self.probed

    def close(self) -> None:
        self.link.disconnect("session closed")
        if self.recorder is not None:
            self.recorder.note("counters", self.monitor.counters.as_dict())
            self.recorder.close()
