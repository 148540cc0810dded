"""Wall-clock pacing for the in-process simulation, so `sim --hmi` runs at the loop's real period."""
from __future__ import annotations

from cranecat.ethercat.cyclic import Ticker


class PacedIO:
    """A SlaveIO that waits for the next period before each exchange (absolute deadlines)."""

    def __init__(self, io, period_s: float):
        self._io = io
        self._ticker = Ticker(period_s)

    @property
    def overruns(self) -> int:
        return self._ticker.overruns

    def exchange(self, outputs, now_s):
        self._ticker.wait()
        return self._io.exchange(outputs, now_s)

    def __getattr__(self, name):        # truth(), input_lost, plant ... of the wrapped io
        return getattr(self._io, name)
