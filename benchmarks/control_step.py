"""Time one full control step: decode input PDO -> FK -> combined IK -> PID -> encode output PDO.

Two implementations in the same run, each on the PDO frames recorded from a closed-loop run of
the thesis path against the simulated slaves; the frames are replayed into a fresh controller
(which must produce byte-identical output frames) and only the master side is timed:
- cranecat fast path: codec.decode_fast -> CranecatController.step (closed-form FK / IK /
  inverse velocity kinematics, PI, inverse valve model) -> codec.encode_fast;
- the seed algorithm as the PLC computed it, written with modern-robotics, on the frames and
  references of a seed-controller run: FKinSpace,
  IKinSpace (5-joint chain, eomg 1e-5, ev 1e-7, 50 iterations), JacobianSpace + pinv for q4dot,
  the PLC's PID and servo mapping.
Prints median / p90 per step in microseconds and the speed ratio. Goal: <= 25 us, >= 500x.
The controllers run as built by tools/setup.sh (the hot path compiled with Cython, see
cranecat.speedups); when compiled, a child process times them again as pure Python.

    tools/env.sh python benchmarks/control_step.py [--cycles N]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time

import modern_robotics as mr
import numpy as np

from cranecat import speedups
from cranecat.control import ControlConfig, make_controller
from cranecat.control.servo_map import norm_to_pulse
from cranecat.kinematics import inverse, inverse_fast, knuckle_q3, tof_to_q4
from cranecat.kinematics.sensors import TOF_RETRACTED_MM, _Q4_PER_MM as Q4_PER_MM
from cranecat.kinematics.geometry import L1, L2, L3, L4, L5, L6
from cranecat.pdo import codec
from cranecat.plant import CranePlant, PlantParams
from cranecat.sim.firmware_io import FirmwareIO
from cranecat.sim.runner import FIRMWARE_FILTER
from cranecat.sim.scenarios import make_scenario

SERVO_KEYS = ("servo_slew", "servo_jib", "servo_rotator", "servo_boom", "servo_claw", "servo_telescope")
TWO_PI = 2.0 * math.pi


def record_session(controller_name: str, cycles: int):
    """Closed loop against the slaves' firmware on the thesis path, through PDO bytes.

    Returns [(input frame, operator, now, output frame, pos_ref)] per cycle.
    """
    config = ControlConfig.load(None, controller_name)
    controller = make_controller(controller_name, config)
    scenario = make_scenario("path", config)
    plant = CranePlant(PlantParams.load(None), seed=0)
    io = FirmwareIO(plant, FIRMWARE_FILTER[controller_name])
    tx_codec, rx_codec = codec("input_slave", "tx"), codec("output_slave", "rx")
    frame_out = rx_codec.encode_fast({"heartbeat": 0})
    session = []
    for k in range(cycles):
        now = k * 0.01
        slave_outputs = {"output_slave": rx_codec.decode_fast(frame_out), "input_slave": {}}
        frame_in = tx_codec.encode_fast(io.exchange(slave_outputs, now)["input_slave"])
        op = scenario.operator(now)
        frame_out, out = master_step(controller, tx_codec, rx_codec, frame_in, op, now, k)
        session.append((frame_in, op, now, frame_out, out))
    return session


def master_step(controller, tx_codec, rx_codec, frame_in, op, now, heartbeat):
    """What the master does each cycle: decode input PDO -> controller -> encode output PDO."""
    rec = tx_codec.decode_fast(frame_in)
    out = controller.step({"input_slave": rec}, op, now)
    rx = dict(zip(SERVO_KEYS, out.counts))
    rx["heartbeat"] = heartbeat & 0xFFFF
    return rx_codec.encode_fast(rx), out


def replay(controller_name: str, session, passes: int = 3) -> list[float]:
    """Time master_step on the recorded frames, `passes` times, each with a fresh controller
    (which must take the same decisions: checked frame by frame)."""
    samples = []
    for _ in range(passes):
        samples += _replay_once(controller_name, session)
    return samples


def _replay_once(controller_name: str, session) -> list[float]:
    controller = make_controller(controller_name)
    tx_codec, rx_codec = codec("input_slave", "tx"), codec("output_slave", "rx")
    clock = time.perf_counter_ns
    samples = []
    for k, (frame_in, op, now, frame_out, recorded) in enumerate(session):
        t0 = clock()
        frame, out = master_step(controller, tx_codec, rx_codec, frame_in, op, now, k)
        t1 = clock()
        if frame != frame_out:
            raise AssertionError(f"replay diverged at cycle {k}")
        if recorded.mode == "auto" and recorded.path_running:
            samples.append((t1 - t0) / 1000.0)
    return samples


def scenario_velocity(now: float):
    from cranecat.control.path import path_velocity
    from cranecat.sim.scenarios import PATH_START_S
    return path_velocity(now - PATH_START_S, 0.05 / 3) or (0.0, 0.0, 0.0)


class SeedWithModernRobotics:
    """The PLC's Cartesian step with the Modern Robotics library, as the seed generated it."""

    def __init__(self, config: ControlConfig):
        self.cfg = config
        self.e_prev = [0.0, 0.0, 0.0]
        self.screws_fk = np.array([
            [0, 0, 1, 0, 0, 0],
            [0, 1, 0, -L1, 0, -L2],
            [0, 1, 0, -L1, 0, L3 - L2],
            [0, 0, 0, 1, 0, 0],
        ], dtype=float).T
        self.home = np.array([[1, 0, 0, -L2 + L3 + L5], [0, 1, 0, L4], [0, 0, 1, L1 - L6], [0, 0, 0, 1]], float)

    def _tip_axes(self, q4: float):
        p = np.array([-L2 + L3 + L5 + q4, L4, L1 - L6])
        s5 = np.array([0, 1, 0, -p[2], 0, p[0]])
        s6 = np.array([0, 0, 1, p[1], -p[0], 0])
        return p, s5, s6

    def step(self, rec: dict, x_ref: np.ndarray, v_ref: np.ndarray) -> list[int]:
        g = self.cfg.seed
        q = np.array([-rec["encoder1_rad"], -rec["encoder2_rad"], knuckle_q3(rec["encoder3_rad"]),
                      tof_to_q4(rec["tof_mm"])])
        home = self.home.copy()
        home[0, 3] += q[3]
        mr.FKinSpace(home, self.screws_fk, q)                      # measured tool point (HMI / limits)
        p, s5, s6 = self._tip_axes(q[3])
        chain = np.column_stack([self.screws_fk[:, 0], self.screws_fk[:, 1], self.screws_fk[:, 2], s5, s6])
        ik_home = np.eye(4)
        ik_home[:3, 3] = p
        target = np.eye(4)
        target[:3, 3] = x_ref
        guess = np.array([q[0], q[1], q[2], -(q[1] + q[2]), -q[0]])
        q_ref, _ok = mr.IKinSpace(chain, ik_home, target, guess, 1e-5, 1e-7)
        jac = mr.JacobianSpace(np.column_stack([self.screws_fk, s5, s6]),
                               np.array([q[0], q[1], q[2], q[3], -(q[1] + q[2]), -q[0]]))
        q4_dot = (np.linalg.pinv(jac) @ np.concatenate([np.zeros(3), v_ref]))[3]
        u = []
        for j in range(3):
            e = q_ref[j] - q[j]
            integral = max(-g.integral_limit, min(g.integral_limit, e * 0.01))
            u.append(max(-1.0, min(1.0, g.kp[j] * e + g.ki[j] * integral + g.kd[j] * (e - self.e_prev[j]) / 0.01)))
            self.e_prev[j] = e
        n = q4_dot / g.telescope_max_velocity
        u4 = g.k_out * n if n > 0 else g.k_in * n
        m = self.cfg.servo.mapping
        return [norm_to_pulse(u[0], m["slew"]), norm_to_pulse(-u[2], m["jib"]), 360,
                norm_to_pulse(u[1], m["boom"]), 325, norm_to_pulse(u4, m["telescope"])], q_ref[:3]


class MinimalChain:
    """The seed algorithm as one tight scalar step (no numpy, no dicts, no per-step objects).

    decode input PDO (one struct.unpack_from, fields by position) -> seed sensor scaling
    (knuckle linkage memoised per 12-bit encoder reading) -> FK of the measured joints ->
    combined IK: closed-form position IK on the branch the seed's Newton iteration keeps,
    q4dot = element 4 of pinv(J_s) v (closed form, the seed's axes) -> the PLC's PID (integral
    reset every cycle), telescope direction gains -> servo mapping -> encode output PDO
    (one struct.pack). Checked against the modern-robotics implementation count for count.
    """

    def __init__(self, config: ControlConfig):
        g = config.seed
        self.e_prev = [0.0, 0.0, 0.0]
        self.gains = tuple((g.kp[j], g.ki[j], g.kd[j]) for j in range(3))
        self.integral_limit = g.integral_limit
        self.k_out, self.k_in, self.max_rate = g.k_out, g.k_in, g.telescope_max_velocity
        m = config.servo.mapping
        self.maps = tuple(_pulse_constants(m[name]) for name in ("slew", "jib", "boom", "telescope"))
        tx = codec("input_slave", "tx")
        self.unpack_from = tx._struct.unpack_from
        self.tx_size = tx.size
        names = tx.words
        self.index = tuple(names.index(n) for n in ("encoder1_rad", "encoder2_rad", "encoder3_rad", "tof_mm"))
        rx = codec("output_slave", "rx")
        order = rx.words
        self.pack = rx._struct.pack
        self.out_order = tuple(order.index(n) for n in ("heartbeat", *SERVO_KEYS))
        if self.out_order != tuple(range(7)):
            raise ValueError("output PDO layout changed: heartbeat, servo_slew .. servo_telescope expected")
        self.knuckle = {}
        self.fk = (0.0, 0.0, 0.0)

    def step(self, frame: bytes, x_ref, v_ref, heartbeat: int) -> bytes:
        cos, sin, atan2, acos, sqrt = math.cos, math.sin, math.atan2, math.acos, math.sqrt
        if len(frame) != self.tx_size:
            raise ValueError("input PDO length")
        i1, i2, i3, i4 = self.index
        v = self.unpack_from(frame)
        # Sensor scaling (seed-facts §1).
        q1, q2 = -v[i1], -v[i2]
        enc3 = v[i3]
        q3 = self.knuckle.get(enc3)
        if q3 is None:
            q3 = self.knuckle[enc3] = knuckle_q3(enc3)
        q4 = (v[i4] - TOF_RETRACTED_MM) * Q4_PER_MM
        # FK of the measured joints (HMI / workspace limits).
        c1, s1 = cos(q1), sin(q1)
        c2, s2 = cos(q2), sin(q2)
        phi = q2 + q3
        c_phi, s_phi = cos(phi), sin(phi)
        arm = L5 + q4
        rho = -L2 + L3 * c2 + arm * c_phi - L6 * s_phi
        self.fk = (rho * c1 - L4 * s1, rho * s1 + L4 * c1, L1 - L3 * s2 - arm * s_phi - L6 * c_phi)
        # Position IK, closed form: slew branch rho > 0, elbow on the side the joints are on.
        x, y, z = x_ref
        radial_sq = x * x + y * y - L4 * L4
        tool_link = sqrt(arm * arm + L6 * L6)
        tool_offset = atan2(L6, arm)
        height = L1 - z
        rho_t = sqrt(radial_sq) if radial_sq > 0.0 else 0.0
        reach = rho_t + L2
        elbow_cos = (reach * reach + height * height - L3 * L3 - tool_link * tool_link) / (2.0 * L3 * tool_link)
        if radial_sq > 0.0 and -1.0 < elbow_cos < 1.0:
            elbow = acos(elbow_cos)
            if q3 + tool_offset < 0.0:
                elbow = -elbow
            r1 = atan2(y, x) - atan2(L4, rho_t)
            r2 = atan2(height, reach) - atan2(tool_link * sin(elbow), L3 + tool_link * cos(elbow))
            r3 = elbow - tool_offset
            # Same 2 pi turn as the measurement (what Newton from q_now converges to).
            r1 += TWO_PI * round((q1 - r1) / TWO_PI)
            r2 += TWO_PI * round((q2 - r2) / TWO_PI)
        else:                        # edge of reach: the library's Newton iteration
            r1, r2, r3 = inverse_fast(x, y, z, q1, q2, q3, q4)
        # Telescope rate: element 4 of pinv(J_s) (0, 0, 0, v), the seed's tip axes (B.8).
        vx, vy, vz = v_ref
        arm2 = arm + q4
        rho_p = -L2 + L3 * c2 + arm2 * c_phi - L6 * s_phi
        q1_rate = (vy * c1 - vx * s1) / rho_p
        a3 = -arm2 * s_phi - L6 * c_phi
        b3 = -arm2 * c_phi + L6 * s_phi
        a2 = a3 - L3 * s2
        b2 = b3 - L3 * c2
        rhs_r = vx * c1 + vy * s1 + L4 * q1_rate
        g_rr = (2.0 * (a2 * a2 - a2 * a3 + a3 * a3)) / 3.0 + c_phi * c_phi
        g_zz = (2.0 * (b2 * b2 - b2 * b3 + b3 * b3)) / 3.0 + s_phi * s_phi
        g_rz = (2.0 * a2 * b2 - a2 * b3 - a3 * b2 + 2.0 * b3 * a3) / 3.0 - c_phi * s_phi
        det = g_rr * g_zz - g_rz * g_rz
        q4_dot = (c_phi * (g_zz * rhs_r - g_rz * vz) - s_phi * (g_rr * vz - g_rz * rhs_r)) / det
        # PID (integral reset every cycle: I = clamp(e * dt)), saturated to [-1, 1].
        e_prev = self.e_prev
        limit = self.integral_limit
        (kp1, ki1, kd1), (kp2, ki2, kd2), (kp3, ki3, kd3) = self.gains
        e1, e2, e3 = r1 - q1, r2 - q2, r3 - q3
        i1, i2, i3 = e1 * 0.01, e2 * 0.01, e3 * 0.01
        i1 = limit if i1 > limit else -limit if i1 < -limit else i1
        i2 = limit if i2 > limit else -limit if i2 < -limit else i2
        i3 = limit if i3 > limit else -limit if i3 < -limit else i3
        u1 = kp1 * e1 + ki1 * i1 + kd1 * (e1 - e_prev[0]) / 0.01
        u2 = kp2 * e2 + ki2 * i2 + kd2 * (e2 - e_prev[1]) / 0.01
        u3 = kp3 * e3 + ki3 * i3 + kd3 * (e3 - e_prev[2]) / 0.01
        e_prev[0], e_prev[1], e_prev[2] = e1, e2, e3
        u1 = 1.0 if u1 > 1.0 else -1.0 if u1 < -1.0 else u1
        u2 = 1.0 if u2 > 1.0 else -1.0 if u2 < -1.0 else u2
        u3 = 1.0 if u3 > 1.0 else -1.0 if u3 < -1.0 else u3
        n = q4_dot / self.max_rate
        u4 = self.k_out * n if n > 0 else self.k_in * n
        m_slew, m_jib, m_boom, m_tel = self.maps
        return self.pack(heartbeat & 0xFFFF, _pulse(u1, m_slew), _pulse(-u3, m_jib), 360, _pulse(u2, m_boom),
                         325, _pulse(u4, m_tel))


def _pulse_constants(mapping):
    end_pos, start_pos, start_neg, end_neg = mapping
    return float(start_pos), float(start_neg), (end_pos - end_neg) / 2.0, (start_pos + start_neg) / 2.0


def _pulse(u: float, m) -> int:
    """norm_to_pulse (seed mapping, round half up, UINT wrap) from precomputed constants."""
    start_pos, start_neg, k, mid = m
    pulse = start_pos + k * u if u > 0 else start_neg + k * u if u < 0 else mid
    return int(math.floor(pulse + 0.5)) % 65536


def time_seed_mr(workload, count: int) -> tuple[list[float], float]:
    """The seed's step with modern-robotics on frames and references of a seed-controller run."""
    dec, enc = codec("input_slave", "tx"), codec("output_slave", "rx")
    seed = SeedWithModernRobotics(ControlConfig.load(None, "seed"))
    stride = max(1, len(workload) // count)
    samples, worst_ik_diff, frames = [], 0.0, []
    for k, (frame, x_ref, v_ref) in enumerate(workload[::stride][:count]):
        x_ref, v_ref = np.array(x_ref), np.array(v_ref)
        t0 = time.perf_counter_ns()
        rec = dec.decode_fast(frame)
        counts, q_ref = seed.step(rec, x_ref, v_ref)
        rx = dict(zip(SERVO_KEYS, counts))
        rx["heartbeat"] = k & 0xFFFF
        frames.append(enc.encode_fast(rx))
        samples.append((time.perf_counter_ns() - t0) / 1000.0)
        q_now = (-rec["encoder1_rad"], -rec["encoder2_rad"], knuckle_q3(rec["encoder3_rad"]),
                 tof_to_q4(rec["tof_mm"]))
        closed_form = inverse(x_ref, q_now)
        worst_ik_diff = max(worst_ik_diff, max(abs(a - b) for a, b in zip(closed_form, q_ref)))
    return samples, worst_ik_diff, frames


def time_minimal(workload, count: int, mr_frames: list[bytes], passes: int = 3) -> tuple[list[float], int]:
    """MinimalChain: first on the modern-robotics steps (frames compared), then timed on every
    cycle of the workload, `passes` times with a fresh chain."""
    config = ControlConfig.load(None, "seed")
    chain = MinimalChain(config)
    stride = max(1, len(workload) // count)
    mismatches = sum(chain.step(frame, x_ref, v_ref, k) != mr_frames[k]
                     for k, (frame, x_ref, v_ref) in enumerate(workload[::stride][:count]))
    clock = time.perf_counter_ns
    samples = []
    for _ in range(passes):
        chain = MinimalChain(config)
        step = chain.step
        for k, (frame, x_ref, v_ref) in enumerate(workload):
            t0 = clock()
            step(frame, x_ref, v_ref, k)
            samples.append((clock() - t0) / 1000.0)
    return samples, mismatches


def pure_python_medians(cycles: int) -> dict | None:
    """The controllers' medians with every module as Python (a child process), when this one
    runs compiled modules; None otherwise."""
    if not any(state == "compiled" for state in speedups.status().values()):
        return None
    env = dict(os.environ, **{speedups.PURE_ENV: "1"})
    child = subprocess.run([sys.executable, __file__, "--cycles", str(cycles), "--medians-json"],
                           env=env, capture_output=True, text=True, check=True)
    return json.loads(child.stdout.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=6150, help="loop cycles (6150 = the whole path)")
    parser.add_argument("--seed-steps", type=int, default=300, help="steps timed for the modern-robotics seed")
    parser.add_argument("--medians-json", action="store_true",
                        help="only time the two controllers, print their medians as JSON (used for "
                             "the pure-Python comparison run)")
    args = parser.parse_args()
    fast = replay("cranecat", record_session("cranecat", args.cycles))
    seed_session = record_session("seed", args.cycles)
    seed_fast = replay("seed", seed_session)
    if args.medians_json:
        print(json.dumps({"seed": statistics.median(seed_fast), "cranecat": statistics.median(fast)}))
        return
    pure = pure_python_medians(args.cycles)
    seed_workload = [(frame, out.pos_ref, scenario_velocity(now)) for frame, _, now, _, out in seed_session
                     if out.mode == "auto" and out.path_running]
    slow, ik_diff, mr_frames = time_seed_mr(seed_workload, args.seed_steps)
    minimal, mismatches = time_minimal(seed_workload, args.seed_steps, mr_frames)
    slow_median = statistics.median(slow)
    q = statistics.quantiles
    print("one full control step (decode input PDO -> FK -> combined IK -> PID -> encode output PDO)")
    print(f"  seed algorithm, modern-robotics : median {slow_median:9.1f} us   p90 {q(slow, n=10)[-1]:9.1f} us"
          f"   ({len(slow)} steps)")
    for label, samples in (("minimal chain (seed algorithm)    ", minimal),
                           ("seed controller, full step       ", seed_fast),
                           ("cranecat controller, full step   ", fast)):
        median = statistics.median(samples)
        print(f"  {label}: median {median:9.2f} us   p90 {q(samples, n=10)[-1]:9.2f} us   "
              f"({len(samples)} steps)   speed-up {slow_median / median:6.0f} x")
        print(f"      goal <= 25 us: {'met' if median <= 25 else 'NOT met'};  >= 500 x: "
              f"{'met' if slow_median / median >= 500 else 'NOT met'}")
    print(f"  {speedups.summary_line()}")
    if pure is not None:
        for name in ("seed", "cranecat"):
            compiled = statistics.median(fast if name == "cranecat" else seed_fast)
            print(f"      {name} controller as pure Python (same run, {speedups.PURE_ENV}=1): median "
                  f"{pure[name]:6.2f} us -> compiled {compiled:6.2f} us ({pure[name] / compiled:.2f} x)")
    print(f"  IKinSpace vs closed-form inverse, worst joint difference: {ik_diff:.2e} rad")
    print(f"  minimal chain vs modern-robotics output frames: {len(mr_frames) - mismatches} of {len(mr_frames)} identical")
    if mismatches:
        raise SystemExit("minimal chain disagrees with the modern-robotics seed step")


if __name__ == "__main__":
    main()
