"""Control box: joystick normalisation (seed FB_JoystickInputScaling) and operator input."""
from __future__ import annotations

from dataclasses import dataclass

from .config import JOYSTICK_AXES, JoystickConfig


@dataclass(frozen=True)
class OperatorInput:
    """Everything the operator sets: control box (selectors, joysticks, buttons) and HMI switches.

    Joystick values are raw EL3255 counts in the order left_x, left_y, right_x, right_y;
    0 means the wire is lost.
    """
    manual: bool = False
    auto: bool = False
    joystick_raw: tuple[int, ...] = (16265, 16369, 16370, 16365)     # 4 axes
    button_left: bool = False          # ch7: telescope in (Manual)
    button_left_front: bool = False    # ch6: telescope out
    button_right: bool = False         # ch8: claw +
    button_right_front: bool = False   # ch5: claw -
    path_mode: bool = False            # HMI PATH/JOYSTICK switch
    start_path: bool = False           # HMI Start Path (rising edge starts the path)
    heave: bool = False                # HMI Heave switch


def neutral_raw(config: JoystickConfig) -> tuple[int, ...]:
    return tuple(int(config.calibration[a][1]) for a in JOYSTICK_AXES)


def raw_for(config: JoystickConfig, axis: str, u: float) -> int:
    """Raw count that normalises to deflection u (for scripted joystick scenarios)."""
    lo, neutral, hi = config.calibration[axis]
    return int(round(neutral + u * ((hi - neutral) if u >= 0 else (neutral - lo))))


def normalise_axis(raw: int, calibration: tuple[float, float, float], deadband: float) -> float:
    """Seed rule: d = raw - neutral; outside the deadband scale to the calibrated end, clamp ±1.

    The deadband is not subtracted, so u jumps to about ±0.023 at its edge (seed-facts §2).
    raw == 0 is a lost wire and gives 0.
    """
    if raw == 0:
        return 0.0
    lo, neutral, hi = calibration
    d = raw - neutral
    if d > deadband:
        u = d / (hi - neutral)
    elif d < -deadband:
        u = d / (neutral - lo)
    else:
        return 0.0
    return max(-1.0, min(1.0, u))


@dataclass(frozen=True, slots=True)
class Sticks:
    left_x: float = 0.0
    left_y: float = 0.0
    right_x: float = 0.0
    right_y: float = 0.0


_last_normalised: tuple | None = None     # one-entry memo: sticks rarely change between cycles


def normalise(op: OperatorInput, config: JoystickConfig) -> Sticks:
    """All four axes; zero unless the Manual or the Auto selector is on."""
    global _last_normalised
    if not (op.manual or op.auto):
        return Sticks()
    raw = op.joystick_raw
    memo = _last_normalised
    if memo is not None and memo[0] == raw and memo[1] is config:
        return memo[2]
    cal = config.calibration
    band = config.deadband
    sticks = Sticks(normalise_axis(raw[0], cal["left_x"], band), normalise_axis(raw[1], cal["left_y"], band),
                    normalise_axis(raw[2], cal["right_x"], band), normalise_axis(raw[3], cal["right_y"], band))
    _last_normalised = (raw, config, sticks)
    return sticks


def cartesian_velocity(sticks: Sticks, speed: float) -> tuple[float, float, float]:
    """Seed P_CartesianVelFromJoystick: vx = LY, vy = LX, vz = -RY (inverted), times speed."""
    return speed * sticks.left_y, speed * sticks.left_x, -speed * sticks.right_y


def cartesian_sticks_active(sticks: Sticks) -> bool:
    """Seed flags 2, 3, 4 (right Y, left X, left Y): the sticks that command a Cartesian velocity."""
    return sticks.right_y != 0.0 or sticks.left_x != 0.0 or sticks.left_y != 0.0
