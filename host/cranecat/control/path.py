"""The thesis's Cartesian test path (seed P_PathGeneration_2, seed-facts §7)."""
from __future__ import annotations

from bisect import bisect_right as _bisect_right

# (end time s, direction per axis in units of the path speed)
SEGMENTS = (
    (6.0, (1, 0, 0)),
    (12.0, (0, 1, 0)),
    (18.0, (0, 0, 1)),
    (24.0, (1, -1, 0)),
    (39.0, (0, 1, 0)),
    (51.0, (-1, -1, 0)),
    (55.5, (0, 0, -1)),
    (58.5, (0, -1, 0)),
)
PATH_DURATION_S = SEGMENTS[-1][0]
_SEGMENT_ENDS = tuple(end for end, _ in SEGMENTS)
_SEGMENT_DIRECTIONS = tuple(direction for _, direction in SEGMENTS)


def path_velocity(t: float, speed: float) -> tuple[float, float, float] | None:
    """Velocity at time t since Start Path; None once the path has finished (t >= 58.5 s)."""
    if t < 0.0:
        return 0.0, 0.0, 0.0
    # The first segment with t < end, by bisection (called twice per control cycle).
    i = _bisect_right(_SEGMENT_ENDS, t)
    if i == len(SEGMENTS):
        return None
    direction = _SEGMENT_DIRECTIONS[i]
    return speed * direction[0], speed * direction[1], speed * direction[2]


def path_displacement(t: float, speed: float) -> tuple[float, float, float]:
    """Integral of path_velocity from 0 to t (the ideal reference relative to the start)."""
    out = [0.0, 0.0, 0.0]
    start = 0.0
    for end, direction in SEGMENTS:
        span = min(t, end) - start
        if span <= 0:
            break
        for i in range(3):
            out[i] += speed * direction[i] * span
        start = end
    return out[0], out[1], out[2]


class PathGenerator:
    """Start Path rising edge starts the timer; running until 58.5 s, then Finish."""

    def __init__(self, speed: float):
        self.speed = speed
        self.start_s: float | None = None
        self.finished = False
        self._last_button = False

    def reset(self) -> None:
        self.start_s = None
        self._last_button = False

    @property
    def running(self) -> bool:
        return self.start_s is not None

    def update_with_preview(self, start_button: bool, now_s: float, lead_s: float):
        """update() and preview() in one call: (velocity now, velocity lead_s ahead)."""
        v = self.update(start_button, now_s)
        if self.start_s is None:
            return v, v
        return v, path_velocity(now_s + lead_s - self.start_s, self.speed) or (0.0, 0.0, 0.0)

    def update(self, start_button: bool, now_s: float) -> tuple[float, float, float]:
        if start_button and not self._last_button and self.start_s is None:
            self.start_s = now_s
            self.finished = False
        self._last_button = start_button
        if self.start_s is None:
            return 0.0, 0.0, 0.0
        v = path_velocity(now_s - self.start_s, self.speed)
        if v is None:                 # Finish; Start Path is reset
            self.start_s = None
            self.finished = True
            return 0.0, 0.0, 0.0
        return v
