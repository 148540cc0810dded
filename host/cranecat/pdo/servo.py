"""The output slave's servo channels as esi/slaves.yaml defines them (via the generated layout).

The YAML is the one place the servo range (PCA9685 ticks) and the neutral counts are written;
the controller, the plant and the configuration checks read them from here.
"""
from __future__ import annotations

from cranecat.pdo import servo_limits

_TABLE = tuple((name, int(lo), int(hi), int(neutral)) for name, lo, hi, neutral in servo_limits())

#: Output-slave channels in PCA9685 order (servo_slew .. servo_telescope).
CHANNELS: tuple[str, ...] = tuple(name for name, _, _, _ in _TABLE)
#: [min, max] per channel.
LIMITS: dict[str, tuple[int, int]] = {name: (lo, hi) for name, lo, hi, _ in _TABLE}
#: Neutral count per channel, in channel order.
NEUTRAL: tuple[int, ...] = tuple(neutral for _, _, _, neutral in _TABLE)
#: The range every channel accepts (the slave clamps each channel to its own [min, max]).
COUNT_MIN: int = max(lo for _, lo, _, _ in _TABLE)
COUNT_MAX: int = min(hi for _, _, hi, _ in _TABLE)
