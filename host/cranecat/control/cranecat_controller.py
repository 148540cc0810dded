"""The cranecat controller: what the thesis says the seed lacks (§8.2), none of its quirks.

Auto chain per cycle:
1. Health: every sensor ok bit, encoder zeros valid, sample counter advancing, fresh ToF ranges
   (loss or stale data -> Idle).
2. Reference kept in the ground frame {f} (entering Auto, and Start Path, anchor it at the
   current tool point),
   integrated from the path / joystick velocity, never snapped back; workspace box on it.
3. Heave: {f} -> {s} with the firmware's fused (complementary) tilt, two-sided; the gyro tilt
   rate feeds the reference velocity (optionally the tilt is also predicted `lead_s` ahead).
4. Telescope planned from the reach to the target (keeps boom and jib bent), closed loop on a
   ToF observer; q1..q3 from the closed-form position IK at the observed telescope length.
5. Per joint: w = qdot_ff + kp e + ki integral(e), qdot_ff from the inverse velocity kinematics
   of the path velocity previewed by the actuator lag; anti-windup (integration stops while the
   command saturates or an end stop blocks); end stops stop motion toward them only.
6. Inverse valve model -> counts: deadband jump (the deadband fitted online, starting below the
   model so it cannot limit-cycle before it has learnt), flow curve and direction-dependent
   maximum velocity, telescope-length dependent; the command divided by the online valve gain.
"""
from __future__ import annotations

import math

from cranecat.kinematics import (IKError, crane_to_frame_xyz, forward_xyz, frame_to_crane_xyz,
                                 knuckle_q3_table, tof_to_q4)
from cranecat.kinematics.geometry import L1, L2, L3, L5

from . import ik
from .base import AUTO, IDLE, MANUAL, ControlOutput, select_mode, sensor_fault
from .config import ControlConfig
from .frames import Vec3, limit_to_box
from .joint_velocity import joint_rates
from .joystick import OperatorInput, Sticks, cartesian_velocity, normalise
from .path import PathGenerator
from .servo_map import claw_pulse, manual_counts, rotator_pulse
from .valve_model import TELESCOPE_PER_M, DeadbandAdapter, GainEstimator, InverseValve, ValveIdentifier

HEALTH_REQUIRED = ("enc1_ok", "enc2_ok", "enc3_ok", "tof_ok", "imu_ok", "zero_valid")
HEALTH_MASK = 0b111111          # the same bits in the raw health word (esi/slaves.yaml)
Joints = tuple[float, float, float, float]
VALVE_CHANNEL = (0, 3, 1, 5)        # q1 slew -> ch 1, q2 boom -> ch 4, q3 jib -> ch 2, q4 -> ch 6


class SensorHealth:
    """Auto needs every sensor: ok bits, a sample counter that advances, fresh ToF ranges."""

    def __init__(self, stale_timeout_s: float, tof_timeout_s: float):
        self.stale_timeout_s = stale_timeout_s
        self.tof_timeout_s = tof_timeout_s
        self.last_counter: int | None = None
        self.counter_changed_s = -math.inf
        self.tof_fresh_s = -math.inf
        self.last_tof: float | None = None

    def update(self, rec: dict | None, now_s: float) -> bool:
        if rec is None:
            return False
        counter = rec["sample_counter"]
        if counter != self.last_counter:
            self.last_counter = counter
            self.counter_changed_s = now_s
        # The slave's sensor cycle is faster than the loop, so a tof_fresh flag can fall
        # between two exchanges; a changed range also proves the ToF alive.
        if rec.get("tof_fresh") or rec["tof_mm"] != self.last_tof:
            self.tof_fresh_s = now_s
        self.last_tof = rec["tof_mm"]
        word = rec.get("health")
        if word is not None:          # decoded PDO: test the raw word in one go
            if word & HEALTH_MASK != HEALTH_MASK:
                return False
        elif not all(rec.get(bit) for bit in HEALTH_REQUIRED):
            return False
        return (now_s - self.counter_changed_s <= self.stale_timeout_s
                and now_s - self.tof_fresh_s <= self.tof_timeout_s)


class TelescopeObserver:
    """q4 between ToF ranges: predicted with the commanded rate plus a learnt rate bias (what
    the real valve does differently from the model), corrected by each new range."""

    def __init__(self, alpha: float, beta: float):
        self.alpha = alpha
        self.beta = beta
        self.q4: float | None = None
        self.rate_bias = 0.0
        self.since_range_s = 0.0
        self.last_measured: float | None = None

    def update(self, q4_measured: float, fresh: bool, commanded_rate: float, dt: float) -> float:
        if self.q4 is None:
            self.q4 = q4_measured
            self.last_measured = q4_measured
            return self.q4
        self.q4 += (commanded_rate + self.rate_bias) * dt
        self.since_range_s += dt
        if fresh or q4_measured != self.last_measured:    # a new range
            residual = q4_measured - self.q4
            self.q4 += self.alpha * residual
            self.rate_bias += self.beta * residual / max(self.since_range_s, dt)
            self.since_range_s = 0.0
        self.last_measured = q4_measured
        return self.q4


def planned_telescope(target: tuple[float, float, float], reach_ratio: float,
                      limits: tuple[float, float], margin: float) -> float:
    """q4 keeping distance(boom pivot, target) = reach_ratio * (boom + jib): boom and jib stay bent."""
    rho = math.hypot(target[0], target[1])
    reach = math.hypot(rho + L2, target[2] - L1)
    q4 = reach / reach_ratio - L3 - L5
    lo, hi = limits
    # Soft saturation near the ends: the telescope keeps taking part in radial motion, so boom
    # and jib never carry a sudden reversal alone with the telescope parked on a limit.
    if q4 > hi - margin:
        return hi - margin * math.exp(-(q4 - (hi - margin)) / margin)
    if q4 < lo + margin:
        return lo + margin * math.exp((q4 - (lo + margin)) / margin)
    return q4


class CranecatController:
    name = "cranecat"

    def __init__(self, config: ControlConfig, dt: float = 0.01):
        if config.cranecat is None:
            raise ValueError(f"{config.source} is not a cranecat configuration")
        self.config = config
        self.g = config.cranecat
        self.dt = dt
        g = self.g
        self.valves = [
            InverseValve(
                g.valves[name], g.deadband_fraction, g.blend_velocity[i],
                DeadbandAdapter(*g.adapt_range, g.adapt_travel_ratio, g.adapt_shrink_per_s,
                                g.adapt_grow_per_s, g.adapt_floor[i]) if g.adapt else None,
                ValveIdentifier(g.valves[name], g.nominal_servo_lag_s, g.nominal_flow_lag_s,
                                g.nominal_flow_lag_q4_gain, g.identify_start, *g.identify_range,
                                g.identify_rate, g.identify_filter_s) if g.identify else None,
                # A threshold above the joint's command limit never learns: no estimator at all.
                GainEstimator(g.gain_lag_s, g.gain_filter_s, g.gain_threshold[i], g.gain_rate_per_s,
                              *g.gain_range)
                if g.gain_estimate and g.gain_threshold[i] < g.velocity_limit[i] else None)
            for i, name in enumerate(("slew", "boom", "jib", "telescope"))]
        # Per joint, for the loop: kp, ki, integral bound, velocity limit, end stop low, high,
        # the valve's command_at and its output channel.
        self._joint_gains = tuple(
            (g.kp[j], g.ki[j], g.integral_limit[j], g.velocity_limit[j], *config.joint_limits[j],
             self.valves[j].command_at, VALVE_CHANNEL[j])
            for j in range(4))
        self.health = SensorHealth(g.stale_timeout_s, g.tof_timeout_s)
        self.observer = TelescopeObserver(g.tof_alpha, g.tof_beta)
        self.path = PathGenerator(config.path_speed)
        self.last_input: dict | None = None
        self._last_auto: ControlOutput | None = None   # Auto's last output, held over a lost frame
        self._missed = 0                               # consecutive cycles without input data
        self._rotator_neutral = rotator_pulse(Sticks(), config.servo)
        self.mode = IDLE
        self.ref_f = (0.0, 0.0, 0.0)
        self._ref_s: tuple = (None, 0.0, (0.0, 0.0, 0.0), False)   # (ref_f, tilt, ref_s, inside the box)
        (x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi) = config.workspace
        self._box = x_lo, x_hi, y_lo, y_hi, z_lo, z_hi
        self.heave_on = False
        self.q_ref: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.q4_ref = 0.0
        self.integral = [0.0, 0.0, 0.0, 0.0]
        self.w_last = [0.0, 0.0, 0.0, 0.0]
        # Per-cycle constants, looked up once (the configuration is fixed for a controller).
        self._telescope_step = g.telescope_rate_limit * dt
        self._telescope_plan = (g.reach_ratio, config.joint_limits[3], g.telescope_margin)

    # --- measurement ---
    def _measure(self, rec: dict) -> tuple[float, float, float, float]:
        q4 = self.observer.update(tof_to_q4(rec["tof_mm"]), bool(rec.get("tof_fresh")),
                                  self.w_last[3], self.dt)
        return -rec["encoder1_rad"], -rec["encoder2_rad"], knuckle_q3_table(rec["encoder3_rad"]), q4

    def _tilt(self, rec: dict) -> tuple[float, float]:
        """Tilt used for heave (rad, predicted over the lead) and its rate (rad/s)."""
        if not self.heave_on:
            return 0.0, 0.0
        limit = self.g.tilt_limit_deg
        rate = math.radians(rec["gyro_rate_dps"])
        theta = math.radians(min(max(rec["tilt_deg"], -limit), limit)) + rate * self.g.lead_s
        return theta, rate

    # --- cycle ---
    def step(self, inputs: dict, op: OperatorInput, now_s: float) -> ControlOutput:
        rec = inputs.get("input_slave")
        faulty = rec is not None and sensor_fault(rec) is not None
        if faulty:
            rec = None          # an unusable reading is a lost sensor: no ride-through, Idle below
        elif rec is None and self._ride_through(op):
            # One lost frame (a late reply on a loaded master) is not sensor loss: Auto holds
            # its last valve counts for at most ride_through_cycles, then the checks below idle.
            self._missed += 1
            assert self._last_auto is not None     # _ride_through checked it
            return self._last_auto
        self._missed = 0
        sensors_ok = self.health.update(rec, now_s)
        if rec is None:
            rec = self.last_input
        sticks = normalise(op, self.config.joystick)
        servo = self.config.servo
        if rec is None:      # nothing measured yet: Manual still works, everything else idles
            counts = manual_counts(op, sticks, servo) if select_mode(op, False) == MANUAL else list(servo.idle)
            return ControlOutput(counts=counts, mode=select_mode(op, False), q=(0.0,) * 4, pos=(0.0,) * 3,
                                 sensors_ok=False)
        self.last_input = rec
        q = self._measure(rec)
        pos = forward_xyz(q[0], q[1], q[2], q[3])
        mode = select_mode(op, sensors_ok)
        if mode != AUTO:
            self.mode = mode
            self.path.reset()
            self.w_last = [0.0] * 4
            counts = manual_counts(op, sticks, servo) if mode == MANUAL else list(servo.idle)
            return ControlOutput(counts=counts, mode=mode, q=q, pos=pos, sensors_ok=sensors_ok)
        if self.mode != AUTO:
            self._enter_auto(rec, op, q, pos)
        self.mode = AUTO
        out = self._last_auto = self._auto(rec, op, sticks, q, pos, now_s)
        return out

    def _ride_through(self, op: OperatorInput) -> bool:
        return (self.mode == AUTO and self._missed < self.g.ride_through_cycles
                and self._last_auto is not None and select_mode(op, True) == AUTO)

    def _enter_auto(self, rec: dict, op: OperatorInput, q: Joints, pos: Vec3) -> None:
        self.heave_on = op.heave
        theta, _ = self._tilt(rec)
        self.ref_f = crane_to_frame_xyz(*pos, theta)
        self.q_ref = (q[0], q[1], q[2])
        self.q4_ref = q[3]
        self.integral = [0.0] * 4

    def _auto(self, rec: dict, op: OperatorInput, sticks: Sticks, q: Joints, pos: Vec3,
              now_s: float) -> ControlOutput:
        cfg, g, dt = self.config, self.g, self.dt
        workspace = cfg.workspace
        if op.heave != self.heave_on:
            # Switching heave re-anchors {f} so the reference in {s} does not jump.
            ref_s = frame_to_crane_xyz(*self.ref_f, self._tilt(rec)[0])
            self.heave_on = op.heave
            self.ref_f = crane_to_frame_xyz(*ref_s, self._tilt(rec)[0])
        theta, theta_rate = self._tilt(rec)
        path_mode = op.path_mode
        path = self.path
        if path_mode:
            idle_path = path.start_s is None
            v_f, v_preview = path.update_with_preview(op.start_path, now_s, g.preview_s)
            if idle_path and path.start_s is not None:
                # Start Path: the path starts where the crane is (seed-facts §7), not where
                # the held reference was: anchor {f} at the measured tool point.
                self.ref_f = crane_to_frame_xyz(*pos, theta)
        else:
            v_f = v_preview = cartesian_velocity(sticks, cfg.joystick.cartesian_speed)
        # The reference in {s} and whether it is inside the box carry over from the last cycle
        # while {f} and the tilt stay the same, so a cycle transforms the reference once.
        ref_f = self.ref_f
        last_f, last_theta, ref_s, inside = self._ref_s
        if last_f is not ref_f or last_theta != theta:
            ref_s = frame_to_crane_xyz(*ref_f, theta)
            inside = _inside(ref_s, self._box)
        if v_f[0] or v_f[1] or v_f[2]:
            if not inside:
                v_f = limit_to_box(v_f, ref_s, workspace)
            ref_f = self.ref_f = ref_f[0] + v_f[0] * dt, ref_f[1] + v_f[1] * dt, ref_f[2] + v_f[2] * dt
            ref_s = frame_to_crane_xyz(*ref_f, theta)
            inside = _inside(ref_s, self._box)
        self._ref_s = ref_f, theta, ref_s, inside
        # Feed-forward velocity: a pre-made path is known ahead, so it is previewed by the
        # actuator lag; joystick velocities are used as they come.
        v_ff = v_f
        if path_mode:
            v_ff = v_preview if inside else limit_to_box(v_preview, ref_s, workspace)
        v_s = _velocity_in_crane(self.ref_f, v_ff, theta, theta_rate) if self.heave_on else v_ff

        # Telescope plan (rate limited) and the joint references at the observed q4.
        target_q4 = planned_telescope(ref_s, *self._telescope_plan)
        step = self._telescope_step
        q4_ref = self.q4_ref
        change = target_q4 - q4_ref
        change = step if change > step else -step if change < -step else change
        q4_ref_dot = change / dt
        q4_ref = self.q4_ref = q4_ref + change
        try:
            solution, ik_ok = ik.solve(ref_s, q, ik.inverse_nearest_fast)   # exact closed form
            self.q_ref = solution
            ff = joint_rates((solution[0], solution[1], solution[2], q[3]), v_s, q4_ref_dot) if ik_ok \
                else (0.0, 0.0, 0.0)
        except IKError:
            ik_ok = False             # hold the last reachable joint reference
            ff = (0.0, 0.0, 0.0)
        q_ref = (self.q_ref[0], self.q_ref[1], self.q_ref[2], q4_ref)
        servo = cfg.servo
        rotator = self._rotator_neutral if sticks.right_x == 0.0 else rotator_pulse(sticks, servo)
        counts = [0, 0, rotator, 0, claw_pulse(op, servo), 0]
        # Telescope extension for the valve model, once per cycle (InverseValve.command_at).
        extension = q[3] * TELESCOPE_PER_M
        extension = 0.0 if extension < 0.0 else 1.0 if extension > 1.0 else extension
        w = self._joint_loop(q, q_ref, (*ff, q4_ref_dot), extension, counts)
        return ControlOutput(counts=counts, mode=AUTO, q=q, pos=pos, pos_ref=ref_s, q_ref=q_ref, u=w,
                             tilt_deg=math.degrees(theta) if theta else 0.0, heave_active=self.heave_on,
                             path_running=path.start_s is not None, ik_ok=ik_ok)

    def _joint_loop(self, q, q_ref, feed_forward, extension: float, counts: list[int]) -> list[float]:
        """Joint commands w (returned) and their valve counts (into `counts`, by channel); each
        valve's online estimators learn from this cycle (InverseValve.command_at)."""
        dt = self.dt
        integral = self.integral
        w = []
        for j, (kp, ki, bound, limit, lo, hi, command_at, channel) in enumerate(self._joint_gains):
            q_j = q[j]
            e = q_ref[j] - q_j
            command = feed_forward[j] + kp * e + ki * integral[j]
            if (q_j <= lo and command < 0.0) or (q_j >= hi and command > 0.0):
                command = 0.0                       # end stop: no motion toward it, no integration
                integrate = False
            # Anti-windup: no integration while the command saturates in the error's direction.
            elif command >= limit:
                integrate = e <= 0.0
                command = limit
            elif command <= -limit:
                integrate = e >= 0.0
                command = -limit
            else:
                integrate = True
            if integrate:
                value = integral[j] + e * dt
                integral[j] = bound if value > bound else -bound if value < -bound else value
            w.append(command)
            counts[channel] = command_at(command, extension, q_j, q_ref[j], dt)
        self.w_last = w
        return w


def _inside(p, box) -> bool:
    """Strictly inside the workspace box (x_lo, x_hi, y_lo, y_hi, z_lo, z_hi): no axis needs the limit rule."""
    return box[0] < p[0] < box[1] and box[2] < p[1] < box[3] and box[4] < p[2] < box[5]


def _velocity_in_crane(ref_f, v_f, theta: float, theta_rate: float) -> tuple[float, float, float]:
    """d/dt of p_s = Ry(-theta) p_f - r2a: the path velocity rotated plus the tilt-rate term."""
    c, s = math.cos(theta), math.sin(theta)
    x, _, z = ref_f
    vx = c * v_f[0] - s * v_f[2] + theta_rate * (-s * x - c * z)
    vz = s * v_f[0] + c * v_f[2] + theta_rate * (c * x - s * z)
    return vx, v_f[1], vz
