"""Time the shipped master's control step: decode input PDO -> controller -> encode output PDO.

What is timed, in one run, all CPU time of this thread (time.thread_time_ns), per step:
- cranecat controller (the default of `cranecat sim` / `run`): cranecat.pdo codec
  decode_fast -> cranecat.control.CranecatController.step (closed-form FK / IK, inverse
  velocity kinematics, PI, inverse valve model) -> encode_fast. The PDO frames are recorded
  from a closed-loop run of the thesis path against the simulated slaves and replayed into a
  fresh controller, which must produce byte-identical output frames;
- seed controller (cranecat.control.SeedController, the PLC's logic) the same way, for reference;
- the baseline: the seed's Cartesian step written with modern-robotics as the seed's PLC code
  was generated (FKinSpace, IKinSpace 5-joint chain eomg 1e-5 / ev 1e-7, JacobianSpace + pinv
  for q4dot, the PLC's PID and servo mapping), on the frames of a seed-controller run.
Only Auto cycles with the path running are counted (the other modes do far less work).
Each timed set runs one untimed warm-up pass first, under steady_gc (the master loop's GC
policy: collect, freeze, so only the loop's own objects are tracked). The machine's load is
stated: the load average, and the CPU time other processes used during the timing, from
/proc/stat (CPU time per step is this thread's own, but a busy neighbour on the same core
still slows it through caches and frequency).
Goal: the cranecat controller's p99 <= 50 us (5 % of a 1 kHz cycle) and its median >= 200x
faster than the modern-robotics baseline, judged on the raw samples. Also printed: what reading
the clock costs (each sample includes about one clock call), and the Python bytecodes one step
executes (sys.settrace opcode events over Auto cycles along the path): a figure the machine's
load does not change, for comparing versions of the code.

    tools/env.sh python benchmarks/control_step.py [--cycles N]
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import modern_robotics as mr
import numpy as np

from cranecat.control import ControlConfig, make_controller
from cranecat.control.servo_map import norm_to_pulse
from cranecat.kinematics import inverse, knuckle_q3, tof_to_q4
from cranecat.kinematics.geometry import L1, L2, L3, L4, L5, L6
from cranecat.pdo import codec
from cranecat.plant import CranePlant, PlantParams
from cranecat.realtime import fifo_priority, steady_gc
from cranecat.session.loop import SERVO_KEYS
from cranecat.sim.firmware_io import FirmwareIO
from cranecat.sim.runner import FIRMWARE_FILTER
from cranecat.sim.scenarios import make_scenario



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
    """What the master does each cycle (cranecat.ethercat.io + cranecat.session.loop): decode
    input PDO -> controller -> output record -> encode output PDO."""
    rec = tx_codec.decode_fast(frame_in)
    out = controller.step({"input_slave": rec}, op, now)
    rx = dict(zip(SERVO_KEYS, out.counts))
    rx["heartbeat"] = heartbeat & 0xFFFF
    return rx_codec.encode_fast(rx), out


def replay(controller_name: str, session, passes: int = 3, rt_priority: int = 0) -> list[list[float]]:
    """Time master_step on the recorded frames, `passes` times after one untimed warm-up pass,
    each with a fresh controller (which must take the same decisions: checked frame by frame).
    Under steady_gc, as the master's loop runs (cranecat.ethercat.io), and at SCHED_FIFO
    `rt_priority` if given, as `cranecat run --rt-priority` runs it. One list per pass."""
    with fifo_priority(rt_priority), steady_gc():
        _replay_once(controller_name, session)
        return [_replay_once(controller_name, session) for _ in range(passes)]


def _replay_once(controller_name: str, session) -> list[float]:
    controller = make_controller(controller_name)
    tx_codec, rx_codec = codec("input_slave", "tx"), codec("output_slave", "rx")
    clock = time.thread_time_ns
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


def time_seed_mr(workload, count: int) -> tuple[list[float], float]:
    """The seed's step with modern-robotics on frames and references of a seed-controller run."""
    dec, enc = codec("input_slave", "tx"), codec("output_slave", "rx")
    seed = SeedWithModernRobotics(ControlConfig.load(None, "seed"))
    stride = max(1, len(workload) // count)
    steps = workload[::stride][:count]
    samples, worst_ik_diff, frames = [], 0.0, []
    for frame, x_ref, v_ref in steps[:20]:          # warm-up, untimed
        seed.step(dec.decode_fast(frame), np.array(x_ref), np.array(v_ref))
    seed = SeedWithModernRobotics(ControlConfig.load(None, "seed"))
    for k, (frame, x_ref, v_ref) in enumerate(steps):
        x_ref, v_ref = np.array(x_ref), np.array(v_ref)
        t0 = time.thread_time_ns()
        rec = dec.decode_fast(frame)
        counts, q_ref = seed.step(rec, x_ref, v_ref)
        rx = dict(zip(SERVO_KEYS, counts))
        rx["heartbeat"] = k & 0xFFFF
        frames.append(enc.encode_fast(rx))
        samples.append((time.thread_time_ns() - t0) / 1000.0)
        q_now = (-rec["encoder1_rad"], -rec["encoder2_rad"], knuckle_q3(rec["encoder3_rad"]),
                 tof_to_q4(rec["tof_mm"]))
        closed_form = inverse(x_ref, q_now)
        worst_ik_diff = max(worst_ik_diff, max(abs(a - b) for a, b in zip(closed_form, q_ref)))
    return samples, worst_ik_diff, frames


def clock_cost_us(samples: int = 20000) -> float:
    """Median of two back-to-back readings of the timing clock: its share of every sample."""
    clock = time.thread_time_ns
    deltas = []
    for _ in range(samples):
        t0 = clock()
        deltas.append(clock() - t0)
    return statistics.median(deltas) / 1000.0


def bytecodes_per_step(controller_name: str, session, every: int = 25) -> float:
    """Mean bytecodes master_step executes in Auto with the path running (every `every`-th such
    cycle is traced; the others run untraced so the controller's state is the timed one's)."""
    controller = make_controller(controller_name)
    tx_codec, rx_codec = codec("input_slave", "tx"), codec("output_slave", "rx")
    executed = 0

    def tracer(frame, event, _arg):
        nonlocal executed
        frame.f_trace_opcodes = True
        frame.f_trace_lines = False
        if event == "opcode":
            executed += 1
        return tracer

    traced = 0
    for k, (frame_in, op, now, _frame_out, recorded) in enumerate(session):
        trace = recorded.mode == "auto" and recorded.path_running and k % every == 0
        if trace:
            sys.settrace(tracer)
        master_step(controller, tx_codec, rx_codec, frame_in, op, now, k)
        if trace:
            sys.settrace(None)
            traced += 1
    return executed / traced


GOAL_P99_US = 50.0
GOAL_RATIO = 200.0


def p99(samples: list[float]) -> float:
    return statistics.quantiles(samples, n=100)[-1]


class MachineLoad:
    """CPU time the rest of the machine used while a block ran (Linux /proc/stat), in CPUs."""

    def __enter__(self):
        self._start = self._busy(), time.process_time(), time.monotonic()
        return self

    def __exit__(self, *exc) -> None:
        busy0, own0, wall0 = self._start
        wall = time.monotonic() - wall0
        busy, own = self._busy(), time.process_time() - own0
        self.others = max(0.0, (busy - busy0) - own) / wall if busy is not None and wall > 0 else None

    @staticmethod
    def _busy() -> float | None:
        """Seconds all CPUs spent not idle since boot (None where /proc/stat does not exist)."""
        try:
            with open("/proc/stat") as stat:
                fields = [int(v) for v in stat.readline().split()[1:]]
        except (OSError, ValueError):
            return None
        idle = fields[3] + (fields[4] if len(fields) > 4 else 0)       # idle + iowait
        return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")

    def describe(self) -> str:
        if self.others is None:
            return "other processes' CPU use unknown"
        return f"other processes used {self.others:.2f} of {os.cpu_count()} CPUs meanwhile"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=6150, help="loop cycles (6150 = the whole path)")
    parser.add_argument("--seed-steps", type=int, default=300, help="steps timed for the modern-robotics baseline")
    parser.add_argument("--passes", type=int, default=3, help="timed replays of the shipped controllers")
    parser.add_argument("--rt-priority", type=int, default=0, metavar="PRIO",
                        help="time the shipped controllers at SCHED_FIFO PRIO, as `cranecat run --rt-priority` "
                             "runs the master (needs root); default 0 = normal scheduling")
    args = parser.parse_args()
    cranecat_session = record_session("cranecat", args.cycles)
    seed_session = record_session("seed", args.cycles)
    seed_workload = [(frame, out.pos_ref, scenario_velocity(now)) for frame, _, now, _, out in seed_session
                     if out.mode == "auto" and out.path_running]
    load_before = os.getloadavg()[0]
    clock_us = clock_cost_us()
    with MachineLoad() as load:
        cranecat_passes = replay("cranecat", cranecat_session, passes=args.passes, rt_priority=args.rt_priority)
        seed_passes = replay("seed", seed_session, passes=args.passes, rt_priority=args.rt_priority)
        with steady_gc():
            slow, ik_diff, _frames = time_seed_mr(seed_workload, args.seed_steps)
    cranecat = [t for samples in cranecat_passes for t in samples]
    seed = [t for samples in seed_passes for t in samples]
    slow_median = statistics.median(slow)
    print("one full control step, CPU time of this thread: decode input PDO -> controller.step -> "
          "output record -> encode output PDO")
    print(f"  timed under steady_gc after a warm-up pass, scheduling "
          f"{f'SCHED_FIFO {args.rt_priority}' if args.rt_priority else 'normal'}; machine load: "
          f"load average {load_before:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs, "
          f"{load.describe()}")
    print(f"  baseline: seed algorithm with modern-robotics : median {slow_median:8.1f} us   "
          f"p99 {p99(slow):8.1f} us   ({len(slow)} steps)")
    for label, samples in (("cranecat controller (shipped, default)", cranecat),
                           ("seed controller (shipped, PLC logic)  ", seed)):
        median = statistics.median(samples)
        print(f"  {label}: median {median:8.2f} us   p99 {p99(samples):8.2f} us   "
              f"({len(samples)} steps, {args.passes} passes)   {slow_median / median:5.0f} x the baseline")
    # The same cycles' fastest pass: what the code costs with less of the neighbours' noise
    # (for reading the figures only; the goal is judged on all samples above).
    fastest = [min(times) for times in zip(*cranecat_passes)]
    print(f"  cranecat, each cycle's fastest of {args.passes} passes (noise-reduced, not the goal): "
          f"median {statistics.median(fastest):.2f} us   p99 {p99(fastest):.2f} us")
    median, worst = statistics.median(cranecat), p99(cranecat)
    ratio = slow_median / median
    p99_met, ratio_met = worst <= GOAL_P99_US, ratio >= GOAL_RATIO
    print(f"  goal, cranecat controller: p99 <= {GOAL_P99_US:g} us: {'met' if p99_met else 'NOT met'} "
          f"({worst:.2f} us = {worst / 10:.1f} % of a 1 kHz cycle);  >= {GOAL_RATIO:g} x: "
          f"{'met' if ratio_met else 'NOT met'} ({ratio:.0f} x)")
    print(f"  reading the clock (thread_time_ns, back to back): {clock_us:.2f} us, included in every sample above")
    executed = {name: bytecodes_per_step(name, session)
                for name, session in (("cranecat", cranecat_session), ("seed", seed_session))}
    print(f"  bytecodes per step (sys.settrace, Auto on the path): cranecat {executed['cranecat']:.0f}, "
          f"seed {executed['seed']:.0f}")
    print(f"  IKinSpace vs closed-form inverse, worst joint difference: {ik_diff:.2e} rad")
    return 0 if p99_met and ratio_met else 1


if __name__ == "__main__":
    raise SystemExit(main())
