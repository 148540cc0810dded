"""What both controllers share: mode selection, the output record, measured joints."""
from __future__ import annotations

import math
from dataclasses import dataclass
from operator import le
from typing import Any, Mapping, Protocol, Sequence

from cranecat.kinematics import knuckle_q3, tof_to_q4

from .joystick import OperatorInput

MANUAL, IDLE, AUTO = "manual", "idle", "auto"
MODE_CODES = {MANUAL: 0, IDLE: 1, AUTO: 2}


def select_mode(op: OperatorInput, sensors_ok: bool) -> str:
    """Seed rules: Manual always available; Auto only with healthy sensors; else Idle."""
    if op.manual and not op.auto:
        return MANUAL
    if op.auto and not op.manual and sensors_ok:
        return AUTO
    return IDLE


#: What a reading of each value the controllers use can physically be (the sensor's own range
#: with margin: AS5600 multi-turn angles, VL53L0X up to its 8190 mm "no target", MPU-6050 at
#: its widest scale). A value outside, NaN or inf is a sensor or transfer fault.
SENSOR_RANGES = {
    "encoder1_rad": (-4 * math.pi, 4 * math.pi),
    "encoder2_rad": (-4 * math.pi, 4 * math.pi),
    "encoder3_rad": (-4 * math.pi, 4 * math.pi),
    "tof_mm": (0.0, 8190.0),
    "tilt_deg": (-180.0, 180.0),
    "gyro_rate_dps": (-2000.0, 2000.0),
}


_RANGED_NAMES = tuple(SENSOR_RANGES)
_RANGE_LOWS = tuple(lo for lo, _ in SENSOR_RANGES.values())
_RANGE_HIGHS = tuple(hi for _, hi in SENSOR_RANGES.values())
_NUMBER_TYPES = frozenset((float, int))


def sensor_fault(rec: Mapping) -> str | None:
    """None when every value the controllers read is usable, else what is wrong with it.

    The controllers treat a record with a fault like a lost sensor (Idle), whatever the health
    word claims: a decoded all-0xFF frame, a NaN from a failed conversion, an inf.
    """
    # Every cycle: all values at once with C-level map()s (exact types, so bool or a numpy
    # scalar is refused; <= is False for NaN); the per-value search below only names a fault.
    values: tuple[Any, ...] = tuple(map(rec.get, _RANGED_NAMES))
    health = rec.get("health")
    if (_NUMBER_TYPES.issuperset(map(type, values)) and all(map(le, _RANGE_LOWS, values))
            and all(map(le, values, _RANGE_HIGHS)) and rec.get("sample_counter").__class__ is int
            and (health is None or health.__class__ is int)):
        return None
    return _describe_fault(rec)


def _describe_fault(rec: Mapping) -> str | None:
    for name, (lo, hi) in SENSOR_RANGES.items():
        value = rec.get(name)
        if value.__class__ not in (float, int) or not lo <= value <= hi:   # NaN fails too
            return f"{name}={value!r}"
    if rec.get("sample_counter").__class__ is not int:
        return f"sample_counter={rec.get('sample_counter')!r}"
    health = rec.get("health")
    if health is not None and health.__class__ is not int:
        return f"health={health!r}"
    return None


def measured_joints(rec: dict) -> tuple[float, float, float, float]:
    """Seed sensor scaling (seed-facts §1): q1 = -enc1, q2 = -enc2, q3 from the linkage, q4 from ToF."""
    return (-rec["encoder1_rad"], -rec["encoder2_rad"],
            knuckle_q3(rec["encoder3_rad"]), tof_to_q4(rec["tof_mm"]))


@dataclass(slots=True)
class ControlOutput:
    """One cycle's decision plus what the log and the plots need."""
    counts: list[int]
    mode: str
    q: tuple[float, float, float, float]              # measured joints
    pos: tuple[float, float, float]                   # measured tool point in {s}
    pos_ref: tuple[float, float, float] | None = None  # tool-point reference in {s}
    q_ref: tuple[float, float, float, float] | None = None  # q4 entry = planned / nan
    u: Sequence[float] | None = None                  # joint commands (u in [-1, 1] or rad/s)
    tilt_deg: float = 0.0                             # tilt the controller used
    heave_active: bool = False
    path_running: bool = False
    ik_ok: bool = True
    sensors_ok: bool = True


class Controller(Protocol):
    name: str

    def step(self, inputs: dict, op: OperatorInput, now_s: float) -> ControlOutput:
        """inputs: {"input_slave": tx record | None, "output_slave": tx record | None}."""
        ...
