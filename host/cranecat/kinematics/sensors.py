"""Sensor readings <-> joint coordinates (seed-facts 1, thesis 2.7 and B.4).

* q1 = -encoder1, q2 = -encoder2 (the AS5600s count the other way round);
* q3 from encoder 3 through the knuckle linkage: encoder 3 sits on joint I, the
  kinematics needs joint K (thesis fig. 2.18);
* q4 from the ToF distance: 8.5 mm reads as retracted, 193 mm as the 200 mm stroke.
"""
from __future__ import annotations

from cranecat.errors import InputError
import bisect
import math

from .geometry import Q4_STROKE

# --- encoders 1 and 2 ------------------------------------------------------------------

def slew_from_encoder(encoder1_rad: float) -> float:
    return -encoder1_rad


def encoder_from_slew(q1: float) -> float:
    return -q1


def boom_from_encoder(encoder2_rad: float) -> float:
    return -encoder2_rad


def encoder_from_boom(q2: float) -> float:
    return -q2


# --- telescope ToF ---------------------------------------------------------------------

TOF_RETRACTED_MM = 8.5
TOF_EXTENDED_MM = 193.0
_Q4_PER_MM = Q4_STROKE / (TOF_EXTENDED_MM - TOF_RETRACTED_MM)


def tof_to_q4(distance_mm: float) -> float:
    """Telescope extension q4 (m) from the ToF distance (mm); not clamped, as the seed."""
    return (distance_mm - TOF_RETRACTED_MM) * _Q4_PER_MM


def q4_to_tof(q4: float) -> float:
    """ToF distance (mm) that reads as extension ``q4`` (m)."""
    return q4 / _Q4_PER_MM + TOF_RETRACTED_MM


# --- knuckle linkage (encoder 3 on joint I -> q3 on joint K) ---------------------------

# Link lengths in mm (thesis fig. 2.18, B.4).
_LH, _LI, _LJ, _LK, _LM, _LN = 116.62, 121.93, 13.34, 30.0, 20.0, 16.0
# Linkage angles with the cylinder fully extended (encoder 3 reads 0, q3 = 0).
THETA_I_INIT = 2.3527
THETA_K_INIT = 3.9706
_THETA_H = math.acos((_LH ** 2 + _LJ ** 2 - _LI ** 2) / (2.0 * _LH * _LJ))

# Encoder-3 range the seed accepts (seed-facts 1): >= 0 is impossible after
# calibration, -1.5 rad is the fully folded jib.
ENCODER3_RANGE = (-1.5, -0.00001)


class KnuckleDomainError(InputError, ValueError):
    """The linkage cannot close at this angle."""


# Squares and products the linkage formulas reuse.
_LH_LK_SQ = _LH ** 2 + _LK ** 2
_LJ_LK_SQ = _LJ ** 2 + _LK ** 2
_LH_LK_2 = 2.0 * _LH * _LK
_LJ_LK_2 = 2.0 * _LJ * _LK
_LN_SQ_MINUS_LM_SQ = _LN ** 2 - _LM ** 2
_LI_SQ = _LI ** 2


def knuckle_theta_k(theta_i: float) -> float:
    """Joint-K linkage angle theta_k (rad) from the joint-I angle theta_i (rad).

    Thesis eqs. 2.34-2.40 (B.4): cylinder length x, rocker diagonal l_l, then the two
    triangle angles theta_n + theta_l.  Angles as in table 2.4 (theta_i = 134.8 deg with
    the cylinder fully extended).
    """
    cylinder_sq = _LH_LK_SQ - _LH_LK_2 * math.cos(theta_i)
    rocker_sq = _LJ_LK_SQ - _LJ_LK_2 * math.cos(_THETA_H - theta_i)
    rocker = math.sqrt(rocker_sq)
    theta_n = _acos_checked((rocker_sq + _LN_SQ_MINUS_LM_SQ) / (2.0 * rocker * _LN), theta_i)
    theta_l = _acos_checked((_LI_SQ + rocker_sq - cylinder_sq) / (2.0 * _LI * rocker), theta_i)
    return theta_n + theta_l


def knuckle_q3(encoder3_rad: float, *, clamp: bool = True) -> float:
    """q3 (rad) from encoder 3 (rad), the PLC's sign: q3 = theta_k_init - theta_k.

    ``clamp`` limits the encoder to ``ENCODER3_RANGE`` first, as the seed does; with
    ``clamp=False`` any angle where the linkage closes is accepted.
    """
    if clamp:
        low, high = ENCODER3_RANGE
        encoder3_rad = min(max(encoder3_rad, low), high)
    return THETA_K_INIT - knuckle_theta_k(encoder3_rad + THETA_I_INIT)


def knuckle_encoder3(q3: float, *, tolerance: float = 1e-12) -> float:
    """Encoder-3 angle (rad) that reads as ``q3``: inverse of ``knuckle_q3`` (unclamped).

    q3 falls monotonically with the encoder on [-2.2, 0.2] rad, covering
    ``KNUCKLE_Q3_RANGE`` (about -0.198 ... 3.613 rad).  A sampled table brackets the
    answer, a secant (Illinois) iteration refines it in about three evaluations.
    """
    q3_min, q3_max = KNUCKLE_Q3_RANGE
    if not q3_min <= q3 <= q3_max:
        raise KnuckleDomainError(
            f"q3 = {q3!r} rad outside the linkage range KNUCKLE_Q3_RANGE = {KNUCKLE_Q3_RANGE}"
        )
    # The table's q3 values fall with the index; find samples i, i+1 around q3.
    index = bisect.bisect_left(_TABLE_Q3_ASCENDING, q3)
    upper = len(_TABLE_ENC) - 1 - max(index - 1, 0)
    lower = max(upper - 1, 0)
    low, high = _TABLE_ENC[lower], _TABLE_ENC[upper]
    # f(enc) = q3(enc) - q3 is >= 0 at `low` and <= 0 at `high`.
    f_low = _TABLE_Q3[lower] - q3
    f_high = _TABLE_Q3[upper] - q3
    enc = low
    side = 0
    for _ in range(60):
        if f_low == 0.0:
            return low
        if f_high == 0.0:
            return high
        enc = high - f_high * (high - low) / (f_high - f_low)
        f_enc = knuckle_q3(enc, clamp=False) - q3
        if abs(f_enc) <= tolerance:
            return enc
        if f_enc > 0.0:
            low, f_low = enc, f_enc
            if side == -1:
                f_high *= 0.5   # Illinois step: keeps one end from sticking
            side = -1
        else:
            high, f_high = enc, f_enc
            if side == 1:
                f_low *= 0.5
            side = 1
    return enc


def _acos_checked(value: float, theta_i: float) -> float:
    """acos that names the linkage pose instead of a bare math domain error."""
    if not -1.0 - 1e-12 <= value <= 1.0 + 1e-12:
        raise KnuckleDomainError(f"knuckle linkage does not close at theta_i = {theta_i:.6g} rad")
    return math.acos(min(1.0, max(-1.0, value)))


# Monotonic stretch of the linkage used for the inverse, and the q3 range it covers.
_ENCODER3_BRACKET = (-2.2, 0.2)
_TABLE_ENC = [
    _ENCODER3_BRACKET[0] + (_ENCODER3_BRACKET[1] - _ENCODER3_BRACKET[0]) * i / 96
    for i in range(96)
] + [_ENCODER3_BRACKET[1]]
_TABLE_Q3 = [knuckle_q3(enc, clamp=False) for enc in _TABLE_ENC]
_TABLE_Q3_ASCENDING = _TABLE_Q3[::-1]
KNUCKLE_Q3_RANGE = (_TABLE_Q3[-1], _TABLE_Q3[0])


# Table of knuckle_q3 for the control loop: linear interpolation on a uniform grid over
# ENCODER3_RANGE (the clamp), as (value, slope) per interval. Same cost for every reading
# (a memo of the 4096 encoder steps would miss on each first sight), and 2048 intervals keep it
# within KNUCKLE_TABLE_ERROR_RAD of knuckle_q3 (measured over the range by the tests): four
# orders of magnitude below the encoder's 2 pi / 4096 = 1.5 mrad step.
KNUCKLE_TABLE_INTERVALS = 2048
KNUCKLE_TABLE_ERROR_RAD = 2e-7
_TABLE_LOW, _TABLE_HIGH = ENCODER3_RANGE
_TABLE_STEP = (_TABLE_HIGH - _TABLE_LOW) / KNUCKLE_TABLE_INTERVALS
_TABLE_PER_STEP = 1.0 / _TABLE_STEP
_knots = [knuckle_q3(_TABLE_LOW + i * _TABLE_STEP) for i in range(KNUCKLE_TABLE_INTERVALS)] + [knuckle_q3(_TABLE_HIGH)]
_KNUCKLE_TABLE = tuple((a, b - a) for a, b in zip(_knots, _knots[1:]))
del _knots


def knuckle_q3_table(encoder3_rad: float) -> float:
    """knuckle_q3(encoder3_rad) (clamped as the seed) from the table, within KNUCKLE_TABLE_ERROR_RAD."""
    e = _TABLE_LOW if encoder3_rad < _TABLE_LOW else _TABLE_HIGH if encoder3_rad > _TABLE_HIGH else encoder3_rad
    x = (e - _TABLE_LOW) * _TABLE_PER_STEP
    i = int(x)
    if i == KNUCKLE_TABLE_INTERVALS:          # the upper end itself
        i -= 1
    value, rise = _KNUCKLE_TABLE[i]
    return value + rise * (x - i)

# --- all four joints at once -----------------------------------------------------------

def joints_from_sensors(
    encoder1_rad: float, encoder2_rad: float, encoder3_rad: float, tof_mm: float,
) -> tuple[float, float, float, float]:
    """(q1, q2, q3, q4) from the input slave's readings, the seed's scaling."""
    return (
        -encoder1_rad,
        -encoder2_rad,
        knuckle_q3(encoder3_rad),
        tof_to_q4(tof_mm),
    )


def sensors_from_joints(
    q1: float, q2: float, q3: float, q4: float,
) -> tuple[float, float, float, float]:
    """(encoder1, encoder2, encoder3 in rad, ToF in mm) that read as q; for the plant."""
    return -q1, -q2, knuckle_encoder3(q3), q4_to_tof(q4)
