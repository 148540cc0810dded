"""A proportional valve as a servo count -> joint velocity curve: the parameters the plant
simulates and the controller's inverse valve model inverts, read from a [valve.NAME] table."""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from cranecat.pdo.servo import COUNT_MAX, COUNT_MIN

if TYPE_CHECKING:
    from cranecat.tomlreader import TomlReader

JOINT_VALVES = ("slew", "boom", "jib", "telescope")   # valves that drive q1, q2, q3, q4


@dataclass(frozen=True)
class ValveParams:
    sign: int
    centre: float
    deadband_pos: float
    deadband_neg: float
    span_pos: float
    span_neg: float
    exponent: float
    vmax_pos: float
    vmax_neg: float
    vmax_q4_drop: float
    deadband_shift_q4: float
    hoist_side: int

    # Discrete choices and the absolute spool centre are not magnitudes: perturbing them by
    # 30 % would not describe a crane (350 counts * 1.3 is outside the servo range).
    NOT_PERTURBED = ("sign", "hoist_side", "centre")


def read_valve(reader: "TomlReader", section: str) -> ValveParams:
    """A [valve.NAME] table; shared by the plant and the controller's inverse valve model."""
    return ValveParams(
        sign=reader.choice(section, "sign", (-1, 1)),
        centre=reader.number(section, "centre", COUNT_MIN, COUNT_MAX),
        deadband_pos=reader.number(section, "deadband_pos", 0, 100),
        deadband_neg=reader.number(section, "deadband_neg", 0, 100),
        span_pos=reader.number(section, "span_pos", 1, 200),
        span_neg=reader.number(section, "span_neg", 1, 200),
        exponent=reader.number(section, "exponent", 0.5, 4),
        vmax_pos=reader.number(section, "vmax_pos", 1e-4, 10),
        vmax_neg=reader.number(section, "vmax_neg", 1e-4, 10),
        vmax_q4_drop=reader.number(section, "vmax_q4_drop", 0, 0.9),
        deadband_shift_q4=reader.number(section, "deadband_shift_q4", -50, 50),
        hoist_side=reader.choice(section, "hoist_side", (-1, 0, 1)),
    )
