"""What the page shows, built in the web server's thread from the loop's latest cycle.

The seed's HMI (seed-facts §4): switches PATH/JOYSTICK, Start Path, Heave; lamps Running,
Finish, Heave Active, Solution found, SENSORS LOST, MIN/MAX per joint, Manual/Auto;
read-outs q1..q4, theta, VelRef, Pos{s}, PosRef{s}, PosRef{f} (= r3). Plus the crane drawn
from forward kinematics, the slaves' health words and error counters and the bus figures.
"""
from __future__ import annotations

import math
import time
from typing import Any

from cranecat.kinematics import L1, L2, L3, L4, L5, L6, crane_to_frame_xyz

LIMIT_TOL = 1e-3        # rad / m: a joint this close to its soft end stop lights MIN or MAX
INPUT_COUNTERS = ("enc1_errors", "enc2_errors", "enc3_errors", "tof_errors", "imu_errors", "bus_clears",
                  "cycle_us", "sample_counter")
INPUT_BITS = ("enc1_ok", "enc2_ok", "enc3_ok", "tof_ok", "imu_ok", "zero_valid", "tof_fresh")
MAGNETS = ("enc1_magnet", "enc2_magnet", "enc3_magnet")
OUTPUT_BITS = ("forced_neutral", "not_op", "watchdog_expired", "heartbeat_lost", "pca_fault", "clamped")
OUTPUT_COUNTERS = ("pca_errors", "pca_reinits", "heartbeat_echo")
SERVOS = ("slew", "jib", "rotator", "boom", "claw", "telescope")


def _n(x):
    if x is None:
        return None
    x = float(x)
    return round(x, 6) if math.isfinite(x) else None


def _v(values):
    return None if values is None else [_n(v) for v in values]


def crane_points(q) -> list[tuple[float, float, float]]:
    """Base, boom pivot, knuckle, knuckle with the L4 offset, jib end, tool point in {s}.

    The same chain as cranecat.kinematics.forward_xyz (DH table 2.1): the last point is
    the tool point forward_xyz returns.
    """
    q1, q2, q3, q4 = q
    phi = q2 + q3
    planar = [(0.0, 0.0, 0.0), (-L2, L1, 0.0)]
    rho, z = -L2 + L3 * math.cos(q2), L1 - L3 * math.sin(q2)
    planar += [(rho, z, 0.0), (rho, z, L4)]
    rho, z = rho + (L5 + q4) * math.cos(phi), z - (L5 + q4) * math.sin(phi)
    planar.append((rho, z, L4))
    planar.append((rho - L6 * math.sin(phi), z - L6 * math.cos(phi), L4))
    c1, s1 = math.cos(q1), math.sin(q1)
    return [(r * c1 - lat * s1, r * s1 + lat * c1, zz) for r, zz, lat in planar]


class SnapshotBuilder:
    """Turns (hooks, latest Cycle) into the JSON-able dict the page reads; keeps VelRef state."""

    def __init__(self):
        self._prev_ref = None       # (t, pos_ref) of the previous snapshot
        self._period_stats = ({}, -1.0)     # (stats, monotonic time): sorting 1000 periods at 2 Hz is enough

    def meta(self, hooks) -> dict:
        ctrl = hooks.controller
        config = getattr(ctrl, "config", None)
        limits = getattr(config, "joint_limits", None)
        return {"type": "hello", "controller": getattr(ctrl, "name", "?"),
                "scenario": getattr(hooks.scenario, "name", "?"), "dt": hooks.dt, "transport": hooks.transport,
                "slaves": hooks.slave_names(), "joint_limits": [list(p) for p in limits] if limits else None,
                "servos": list(SERVOS)}

    def _periods(self, hooks) -> dict:
        stats, when = self._period_stats
        now = time.monotonic()
        if now - when >= 0.5:
            stats = hooks.period_stats_us()
            self._period_stats = (stats, now)
        return stats

    def build(self, hooks, c, status: str, stop_reason: str | None) -> dict:
        snap: dict[str, Any] = {"type": "snap", "status": status, "stop_reason": stop_reason}
        snap["bus"] = {"transport": hooks.transport, "al": dict(hooks.slave_state),
                       "counters": dict(hooks.counters), "period_us": self._periods(hooks),
                       "data_valid": dict(hooks.slave_data)}
        snap["events"] = [{"cycle": k, "t": round(t, 3), "kind": kind, "slave": slave, "detail": detail}
                          for k, t, kind, slave, detail in hooks.last_events[-8:]]
        if c is None:
            return snap
        out, op = c.out, c.op
        snap.update(k=c.k, t=round(c.t, 3))
        snap["bus"]["rtt_us"] = _n(c.rtt_s * 1e6) if c.rtt_s is not None else None
        snap["switches"] = {"path_mode": op.path_mode, "start_path": op.start_path, "heave": op.heave}
        snap["overrides"] = dict(c.hmi)
        limits: Any = getattr(getattr(hooks.controller, "config", None), "joint_limits", None)
        if limits:
            mins = [out.q[j] <= limits[j][0] + LIMIT_TOL for j in range(4)]
            maxs = [out.q[j] >= limits[j][1] - LIMIT_TOL for j in range(4)]
        else:
            mins = maxs = [False] * 4
        snap["mode"] = out.mode
        snap["lamps"] = {"running": bool(out.path_running), "finish": c.path_finished,
                         "heave_active": bool(out.heave_active), "solution_found": bool(out.ik_ok),
                         "sensors_lost": not out.sensors_ok, "manual": out.mode == "manual",
                         "auto": out.mode == "auto", "min": mins, "max": maxs}
        vel_ref = None
        if out.pos_ref is not None:
            if self._prev_ref is not None and c.t > self._prev_ref[0]:
                dt = c.t - self._prev_ref[0]
                vel_ref = [(a - b) / dt for a, b in zip(out.pos_ref, self._prev_ref[1])]
            self._prev_ref = (c.t, out.pos_ref)
            x, y, z = out.pos_ref
            ref_f = crane_to_frame_xyz(x, y, z, math.radians(out.tilt_deg))
        else:
            self._prev_ref = None
            ref_f = None
        snap["readouts"] = {"q": _v(out.q), "theta_deg": _n(out.tilt_deg), "vel_ref": _v(vel_ref),
                            "pos_s": _v(out.pos), "pos_ref_s": _v(out.pos_ref), "pos_ref_f": _v(ref_f),
                            "q_ref": _v(out.q_ref)}
        applied = c.inputs.get("output_slave")
        snap["valves"] = {"sent": list(c.outputs["output_slave"].get(f"servo_{s}", 0) for s in SERVOS),
                          "next": list(out.counts),
                          "applied": [applied[f"applied_{s}"] for s in SERVOS] if applied else None}
        points = crane_points(out.q) if all(math.isfinite(v) for v in out.q) else []
        snap["crane"] = {"points": [[_n(a) for a in p] for p in points],
                         "ref": _v(out.pos_ref)}
        inp = c.inputs.get("input_slave")
        snap["health"] = {
            "input_slave": None if inp is None else {
                "bits": {b: bool(inp.get(b)) for b in INPUT_BITS},
                "magnets": {m: inp.get(m) for m in MAGNETS},
                "counters": {k: inp.get(k) for k in INPUT_COUNTERS}},
            "output_slave": None if applied is None else {
                "bits": {b: bool(applied.get(b)) for b in OUTPUT_BITS},
                "counters": {k: applied.get(k) for k in OUTPUT_COUNTERS}},
        }
        return snap
