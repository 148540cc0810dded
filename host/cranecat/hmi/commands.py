"""The HMI's switches as the loop sees them: a bounded queue the loop drains once per cycle.

The seed's HMI switches (P/POUs/Visualization.TcVIS) are toggles that override what the
scripted operator or the joystick device would set: PATH/JOYSTICK (path_mode), Start Path
(start_path), Heave ON/OFF (heave). A switch never touched follows the operator source;
value None hands it back.
"""
from __future__ import annotations

from collections import deque
from dataclasses import replace

SWITCHES = ("path_mode", "start_path", "heave")
QUEUE_LIMIT = 64


class SwitchBoard:
    """Written by the web server thread (submit), read by the loop thread (apply)."""

    def __init__(self, limit: int = QUEUE_LIMIT):
        self.limit = limit
        self.rejected = 0
        self._queue: deque = deque()
        self._overrides: dict[str, bool | None] = dict.fromkeys(SWITCHES)
        self._applied: list[str] = []

    def submit(self, name: str, value: bool | None) -> bool:
        """Queue a switch change (any thread). False when the queue is full."""
        if name not in SWITCHES:
            raise ValueError(f"unknown switch {name!r}; known: {', '.join(SWITCHES)}")
        if value is not None and not isinstance(value, bool):
            raise ValueError(f"switch {name} takes true, false or null, not {value!r}")
        if len(self._queue) >= self.limit:
            self.rejected += 1
            return False
        self._queue.append((name, value))
        return True

    def apply(self, op):
        """The operator input with the HMI's switches in force (loop thread, once per cycle)."""
        queue = self._queue
        while queue:
            name, value = queue.popleft()
            self._overrides[name] = value
            self._applied.append(f"{name} = {'scenario' if value is None else value}")
        ov = self._overrides
        changes = {k: v for k, v in ov.items() if v is not None and getattr(op, k) != v}
        return replace(op, **changes) if changes else op

    def overrides(self) -> dict[str, bool | None]:
        return dict(self._overrides)

    def take_applied(self) -> list[str]:
        if not self._applied:
            return []
        applied, self._applied = self._applied, []
        return applied
