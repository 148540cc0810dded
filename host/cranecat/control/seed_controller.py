"""The seed PLC's controller as it ran, quirks included (seed-facts §1-8).

Kept on purpose: the integral is reset every cycle, servo mapping starts at the "start" values,
the telescope runs open loop with a 10x retraction gain, tilt is clamped one-sided to 0..13 deg
and only 0.3 < theta < 13 is compensated, only the ToF is checked for stale data, the
reference snaps to the measured point whenever nothing commands motion, and the first heave
cycle may snap r3 to the measured point without the r2a offset.
"""
from __future__ import annotations

import math

from cranecat.kinematics import IKError, forward_xyz, telescope_rate_fast

from . import ik

from .base import AUTO, IDLE, MANUAL, ControlOutput, measured_joints, select_mode
from .config import ControlConfig
from .frames import Vec3, limit_to_box, limit_to_end_stops, rot_y
from .joystick import OperatorInput, Sticks, cartesian_sticks_active, cartesian_velocity, normalise
from .path import PathGenerator
from .servo_map import claw_pulse, manual_counts, norm_to_pulse, rotator_pulse

PLC_CYCLE_S = 0.01


class SeedController:
    name = "seed"

    def __init__(self, config: ControlConfig, dt: float = PLC_CYCLE_S):
        if config.seed is None:
            raise ValueError(f"{config.source} is not a seed configuration")
        self.config = config
        self.gains = config.seed
        # The PLC hard-codes dt = 0.01 s, its cycle. At another loop period the integrator and
        # the PID use the real period, and the stale counter keeps its 0.5 s meaning.
        self.dt = dt
        self.stale_limit = max(1, round(self.gains.stale_cycles * PLC_CYCLE_S / dt))
        self.path = PathGenerator(config.path_speed)
        self.stale_count = 0
        self.last_tof: float | None = None
        self.last_input: dict | None = None
        self.e_prev = [0.0, 0.0, 0.0]
        self.pos_ref = (0.0, 0.0, 0.0)
        self.r3 = (0.0, 0.0, 0.0)
        self.theta_start = 0.0
        self.heave_active = False
        self.q_ref: tuple[float, float, float] | None = None

    def step(self, inputs: dict, op: OperatorInput, now_s: float) -> ControlOutput:
        rec = inputs.get("input_slave")
        if rec is None:
            rec = self.last_input     # EtherCAT inputs keep their last value on a lost frame
        if rec is None:
            return ControlOutput(counts=list(self.config.servo.idle), mode=IDLE,
                                 q=(0.0,) * 4, pos=(0.0,) * 3, sensors_ok=False)
        self.last_input = rec
        q = measured_joints(rec)
        pos = forward_xyz(*q)
        sensors_ok = self._tof_alive(rec["tof_mm"])
        sticks = normalise(op, self.config.joystick)
        mode = select_mode(op, sensors_ok)
        servo = self.config.servo
        if mode == MANUAL:
            self.path.reset()
            return ControlOutput(counts=manual_counts(op, sticks, servo), mode=mode, q=q, pos=pos,
                                 sensors_ok=sensors_ok)
        if mode == IDLE:
            self.path.reset()
            self.theta_start = rec["tilt_deg"]   # P_SetZero
            self.pos_ref = pos
            self.heave_active = False
            return ControlOutput(counts=list(servo.idle), mode=mode, q=q, pos=pos, pos_ref=pos,
                                 sensors_ok=sensors_ok)
        return self._auto(rec, op, sticks, q, pos, now_s)

    def _tof_alive(self, tof: float) -> bool:
        """Seed stale check: only the ToF, exact equality with the last cycle, > 50 cycles."""
        if tof == self.last_tof:
            self.stale_count += 1
        else:
            self.stale_count = 0
        self.last_tof = tof
        return self.stale_count <= self.stale_limit

    def _auto(self, rec: dict, op: OperatorInput, sticks: Sticks, q: tuple[float, float, float, float],
              pos: Vec3, now_s: float) -> ControlOutput:
        cfg, gains = self.config, self.gains
        if op.path_mode:
            v = self.path.update(op.start_path, now_s)
        else:
            v = cartesian_velocity(sticks, cfg.joystick.cartesian_speed)
        v = limit_to_box(v, pos, cfg.workspace)
        theta_deg = 0.0
        if op.heave:
            theta_deg = self._heave(rec, op, sticks, v, pos)
        else:
            self.heave_active = False
            self.pos_ref = self._integrate(self.pos_ref, v, pos, self._integrating(op, sticks))
        x_ref = self.pos_ref
        # seed_axes: the PLC's Jacobian applies q4 twice on the dummy axes (seed-facts §8).
        q4_dot = telescope_rate_fast(*q, *v, 1.0, 1.0, seed_axes=True)
        try:
            self.q_ref, ik_ok = ik.solve(x_ref, q)
        except IKError:
            ik_ok = False          # hold the last joint reference
            if self.q_ref is None:
                self.q_ref = (q[0], q[1], q[2])
        u = self._pid(q)
        n = q4_dot / gains.telescope_max_velocity
        u.append(gains.k_out * n if n > 0 else gains.k_in * n)   # not saturated in the PLC
        u = limit_to_end_stops(u, q, cfg.joint_limits)
        servo = cfg.servo
        counts = [
            norm_to_pulse(u[0], servo.mapping["slew"]),
            norm_to_pulse(-u[2], servo.mapping["jib"]),      # servo 2 is flipped
            rotator_pulse(sticks, servo),
            norm_to_pulse(u[1], servo.mapping["boom"]),
            claw_pulse(op, servo),
            norm_to_pulse(u[3], servo.mapping["telescope"]),
        ]
        if not (cartesian_sticks_active(sticks) or op.path_mode or self.heave_active):
            counts[0] = counts[3] = counts[1] = 350
            counts[5] = 340
        return ControlOutput(
            counts=counts, mode=AUTO, q=q, pos=pos, pos_ref=x_ref,
            q_ref=(*self.q_ref, math.nan), u=tuple(u), tilt_deg=theta_deg,
            heave_active=self.heave_active, path_running=self.path.running, ik_ok=ik_ok,
        )

    def _integrating(self, op: OperatorInput, sticks) -> bool:
        """FB_ToolpointPositionIntegrator's condition; uses the *previous* heave flag."""
        return self.path.running or cartesian_sticks_active(sticks) or self.heave_active

    def _integrate(self, ref, v, pos, integrating: bool):
        if integrating:
            dt = self.dt
            return ref[0] + v[0] * dt, ref[1] + v[1] * dt, ref[2] + v[2] * dt
        return pos          # reference snaps to the measured point

    def _heave(self, rec, op, sticks, v, pos) -> float:
        gains, r2a = self.gains, self.config.r2a
        theta_deg = min(max(rec["tilt_deg"] - self.theta_start, 0.0), gains.tilt_max_deg)
        integrating = self._integrating(op, sticks)     # before bHeaveActive is set
        if gains.tilt_on_deg < theta_deg < gains.tilt_max_deg:
            theta = math.radians(theta_deg)
            self.r3 = self._integrate(self.r3, v, pos, integrating)   # may snap to pos, no r2a
            tilted_r2a = rot_y(theta, r2a)
            r = self.r3
            self.pos_ref = rot_y(-theta, (r[0] - tilted_r2a[0], r[1] - tilted_r2a[1], r[2] - tilted_r2a[2]))
        else:
            p = self.pos_ref
            self.r3 = (p[0] + r2a[0], p[1] + r2a[1], p[2] + r2a[2])   # Get3r
            self.pos_ref = self._integrate(self.pos_ref, v, pos, integrating)
        self.heave_active = True
        return theta_deg

    def _pid(self, q) -> list[float]:
        gains, dt = self.gains, self.dt
        bound = gains.integral_limit
        q_ref = self.q_ref
        assert q_ref is not None          # set by _auto before the PID runs
        u = []
        for j in range(3):
            e = q_ref[j] - q[j]
            integral = e * dt                   # reset every cycle, then clamped
            integral = bound if integral > bound else -bound if integral < -bound else integral
            derivative = (e - self.e_prev[j]) / dt
            self.e_prev[j] = e
            value = gains.kp[j] * e + gains.ki[j] * integral + gains.kd[j] * derivative
            u.append(1.0 if value > 1.0 else -1.0 if value < -1.0 else value)
        return u
