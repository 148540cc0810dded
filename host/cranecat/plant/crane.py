"""Joint-space model of the hydraulic crane: servo counts -> spool -> joint velocity -> pose.

Dynamics are neglected as in the thesis (ch. 1): each valve is a servo-positioned spool whose
opening sets the joint velocity through a deadband, a non-linear flow curve and a
direction-dependent maximum, followed by a first-order lag for oil and inertia.
"""
from __future__ import annotations

import math
import random
from typing import Callable, Sequence

from cranecat.pdo.servo import NEUTRAL

from .params import JOINT_VALVES, PlantParams, ValveParams

# PCA9685 channel order (esi/slaves.yaml): slew, jib, rotator, boom, claw, telescope.
CHANNELS = ("slew", "jib", "rotator", "boom", "claw", "telescope")
# Which channel drives q1..q4.
JOINT_CHANNEL = tuple(CHANNELS.index(name) for name in JOINT_VALVES)
TELESCOPE_FULL_M = 0.20   # q4 range used to scale the q4 dependence of the valves

TiltProfile = Callable[[float], tuple[float, float]]   # t -> (tilt deg, tilt rate deg/s)


def no_tilt(_t: float) -> tuple[float, float]:
    return 0.0, 0.0


def valve_velocity(valve: ValveParams, servo_counts: float, q4: float) -> float:
    """Steady-state joint velocity for a servo position (counts) at telescope extension q4."""
    extension = min(max(q4 / TELESCOPE_FULL_M, 0.0), 1.0)
    offset = servo_counts - valve.centre
    direction = 1 if offset > 0 else -1
    joint_direction = direction * valve.sign
    # Start of motion moves with the telescope (thesis §8.2.1): all sides, or only hoisting.
    shift = valve.deadband_shift_q4 * extension
    if valve.hoist_side and joint_direction != valve.hoist_side:
        shift = 0.0
    # Deadband and span are per count side of the centre; vmax per joint direction.
    if direction > 0:
        edge, span = valve.deadband_pos + shift, valve.span_pos
    else:
        edge, span = valve.deadband_neg + shift, valve.span_neg
    vmax = valve.vmax_pos if joint_direction > 0 else valve.vmax_neg
    beyond = abs(offset) - edge
    if beyond <= 0.0:
        return 0.0
    opening = min(beyond / span, 1.0)
    speed = vmax * (1.0 - valve.vmax_q4_drop * extension) * opening ** valve.exponent
    return joint_direction * speed


class CranePlant:
    """Deterministic crane model. `q` = (q1, q2, q3 rad, q4 m); `tilt_deg` = frame tilt."""

    def __init__(self, params: PlantParams, seed: int = 0, tilt: TiltProfile | None = None):
        self.params = params
        self.seed = seed
        self.rng = random.Random(seed)      # the sensor models draw their noise from here
        self.tilt_profile = tilt or no_tilt
        self.t = 0.0
        self.q = list(params.initial_q)
        self.qdot = [0.0, 0.0, 0.0, 0.0]
        neutral = [float(count) for count in NEUTRAL]   # esi/slaves.yaml, channel order
        self.servo = neutral[:]              # servo horn positions, counts
        self.applied = [int(v) for v in neutral]
        self.tilt_deg, self.tilt_rate_dps = self.tilt_profile(0.0)
        self._valves = [params.valves[name] for name in JOINT_VALVES]

    def step(self, dt: float, applied_counts: Sequence[int]) -> None:
        """Advance by dt seconds with the output slave's applied counts held constant."""
        if dt <= 0.0:
            return
        p = self.params
        self.applied = [int(c) for c in applied_counts]
        # Servo: first-order lag, limited to the servo's slew rate.
        alpha = 1.0 - math.exp(-dt / p.servo_time_constant_s) if p.servo_time_constant_s > 0 else 1.0
        max_move = p.servo_rate_counts_per_s * dt
        for i, target in enumerate(self.applied):
            move = (target - self.servo[i]) * alpha
            self.servo[i] += max(-max_move, min(max_move, move))
        extension = min(max(self.q[3] / TELESCOPE_FULL_M, 0.0), 1.0)
        tau = p.flow_time_constant_s * (1.0 + p.flow_time_constant_q4_gain * extension)
        beta = 1.0 - math.exp(-dt / tau) if tau > 0 else 1.0
        for j, valve in enumerate(self._valves):
            velocity = valve_velocity(valve, self.servo[JOINT_CHANNEL[j]], self.q[3])
            self.qdot[j] += (velocity - self.qdot[j]) * beta
            q = self.q[j] + self.qdot[j] * dt
            lo, hi = p.stops[j]
            if q <= lo or q >= hi:
                q = min(max(q, lo), hi)
                self.qdot[j] = 0.0   # the cylinder sits on its end stop
            self.q[j] = q
        self.t += dt
        self.tilt_deg, self.tilt_rate_dps = self.tilt_profile(self.t)

    def state(self) -> dict:
        return {"t": self.t, "q": tuple(self.q), "qdot": tuple(self.qdot),
                "tilt_deg": self.tilt_deg, "tilt_rate_dps": self.tilt_rate_dps}
