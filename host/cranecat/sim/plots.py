"""Thesis-style figures (ch. 7): Cartesian reference vs actual with error, joints, theta_tip."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")        # files only, no display
import matplotlib.pyplot as plt  # noqa: E402

from .log import AXES, CycleLog, task_errors  # noqa: E402


# Where two curves coincide the wide light one stays visible around the thin dark one.
REF_STYLE: dict[str, Any] = {"lw": 3.0, "alpha": 0.45, "color": "tab:blue", "zorder": 2}
MEASURED_STYLE: dict[str, Any] = {"lw": 1.0, "color": "black", "zorder": 3}
EVENT_COLOURS = {"recovery": "tab:red", "slave-silent": "tab:red", "slave-answers": "tab:green",
                 "lost-frame": "tab:orange", "wkc-error": "tab:orange", "late-frame": "tab:olive",
                 "hmi-command": "tab:purple", "loop-start": "grey", "loop-stop": "grey", "mode": "tab:cyan",
                 "sensors-lost": "tab:red", "sensors-ok": "tab:green", "ik": "tab:brown"}


def _legend(ax) -> None:
    """Legend outside the data, right of the axes."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, borderaxespad=0.0)


def mark_events(ax, events, label: bool = False) -> None:
    """Vertical markers at the events' times (bus events, HMI commands), one legend entry per kind.

    Bursts (a WKC error every cycle while a slave is out) draw one marker per 0.2 s and kind.
    """
    drawn: dict[str, float] = {}
    for e in events or ():
        kind = e["kind"]
        if kind == "loop-start" or e["t"] - drawn.get(kind, -1e9) < 0.2:
            continue
        ax.axvline(e["t"], color=EVENT_COLOURS.get(kind, "tab:gray"), lw=0.8, ls="--", alpha=0.8, zorder=1,
                   label=(f"event: {kind}" if label and kind not in drawn else None))
        drawn[kind] = e["t"]


def _has_data(values) -> bool:
    return any(v == v for v in values)


def _auto_mask(log: CycleLog) -> list[bool]:
    return [m == 2 for m in log.columns["mode"]]


def _masked(values, mask):
    return [v if keep else math.nan for v, keep in zip(values, mask)]


def plot_cartesian(log: CycleLog, scenario, path: Path, events=None) -> Path:
    c = log.columns
    t = c["t"]
    auto = _auto_mask(log)
    task_t, task_e, task_target = task_errors(log, scenario)
    fig, axes = plt.subplots(4, 1, figsize=(12, 10), sharex=True, layout="constrained")
    for i, a in enumerate(AXES):
        ax = axes[i]
        ax.plot(t, _masked(c[f"{a}_ref"], auto), label=f"{a.upper()}ref (controller, {{s}})", **REF_STYLE)
        ax.plot(t, c[a], label=f"{a.upper()} measured", **MEASURED_STYLE)
        if task_target:
            ax.plot(task_t, [p[i] for p in task_target], "--", lw=0.9, label=f"{a.upper()} task (ground)")
            ax.plot(t, c[f"{a}_ground"], ":", lw=0.9, label=f"{a.upper()} true (ground)")
        ax.set_ylabel(f"{a.upper()} [m]")
        mark_events(ax, events, label=i == 0)
        _legend(ax)
        ax.grid(alpha=0.3)
    ax = axes[3]
    if task_e:
        for i, a in enumerate(AXES):
            ax.plot(task_t, [e[i] * 1000 for e in task_e], lw=0.9, label=f"e{a.upper()} task")
        ax.set_ylabel("task error [mm]")
    else:
        for a in AXES:
            err = [(r - m) * 1000 for r, m in zip(_masked(c[f"{a}_ref"], auto), c[a])]
            ax.plot(t, err, lw=0.9, label=f"e{a.upper()} = {a.upper()}ref - {a.upper()}")
        ax.set_ylabel("error [mm]")
    _legend(ax)
    ax.grid(alpha=0.3)
    ax.set_xlabel("t [s]")
    fig.suptitle(f"Cartesian results — {log.controller} controller, {log.scenario} (dt {log.dt * 1000:g} ms)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_joints(log: CycleLog, path: Path, events=None) -> Path:
    c = log.columns
    t = c["t"]
    auto = _auto_mask(log)
    fig, axes = plt.subplots(5, 1, figsize=(12, 11), sharex=True, layout="constrained")
    units = ["rad", "rad", "rad", "m"]
    for j in range(4):
        ax = axes[j]
        ax.plot(t, _masked(c[f"q{j + 1}_ref"], auto), label=f"q{j + 1}ref", **REF_STYLE)
        ax.plot(t, c[f"q{j + 1}"], label=f"q{j + 1} measured", **MEASURED_STYLE)
        if _has_data(c[f"q{j + 1}_true"]):         # only a simulator knows the truth
            ax.plot(t, c[f"q{j + 1}_true"], ":", label=f"q{j + 1} true", lw=0.9)
        ax.set_ylabel(f"q{j + 1} [{units[j]}]")
        mark_events(ax, events, label=j == 0)
        _legend(ax)
        ax.grid(alpha=0.3)
    ax = axes[4]
    for j in range(3):
        ref = _masked(c[f"q{j + 1}_ref"], auto)
        ax.plot(t, [r - m for r, m in zip(ref, c[f"q{j + 1}"])], lw=0.9, label=f"e{j + 1} = q{j + 1}ref - q{j + 1}")
    ax.set_ylabel("joint error [rad]")
    _legend(ax)
    ax.grid(alpha=0.3)
    ax.set_xlabel("t [s]")
    fig.suptitle(f"Joint results — {log.controller} controller, {log.scenario}")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_tilt(log: CycleLog, path: Path, events=None) -> Path:
    c = log.columns
    t = c["t"]
    fig, ax = plt.subplots(1, 1, figsize=(12, 3.5), layout="constrained")
    if _has_data(c["tilt_true_deg"]):
        ax.plot(t, c["tilt_true_deg"], label="θtip true", **REF_STYLE)
    ax.plot(t, c["tilt_measured_deg"], label="tilt_deg from the input slave", lw=2.0, color="tab:orange",
            alpha=0.8, zorder=3)
    ax.plot(t, c["tilt_used_deg"], "--", label="θ used by the controller", lw=0.9, color="black", zorder=4)
    ax.set_ylabel("θtip [deg]")
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)
    mark_events(ax, events, label=True)
    _legend(ax)
    fig.suptitle(f"Tilt — {log.controller} controller, {log.scenario}")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_valves(log: CycleLog, path: Path, events=None) -> Path:
    """Valve command the master sent vs the ticks the output slave applied, per channel."""
    from cranecat.pdo import servo_limits

    c = log.columns
    t = c["t"]
    limits = servo_limits()
    fig, axes = plt.subplots(6, 1, figsize=(12, 12), sharex=True, layout="constrained")
    for ch, ax in enumerate(axes):
        name, lo, hi, neutral = limits[ch]
        sent = [v if v else math.nan for v in c[f"cmd{ch + 1}"]]     # 0 = "no command" (neutral)
        applied = c[f"applied{ch + 1}"]
        ax.step(t, sent, where="post", label="command sent (0 = none: not drawn)", **REF_STYLE)
        ax.step(t, applied, where="post", label="applied by the output slave", **MEASURED_STYLE)
        ax.axhline(neutral, color="grey", lw=0.6, ls=":", label=f"neutral {neutral}")
        # The slave applies in cycle k what the controller decided in cycle k-1.
        differ = sum(1 for s_, a in zip(c[f"cmd{ch + 1}"], applied[1:]) if s_ and a != s_)
        ax.set_ylabel(f"{name[6:]}\n[tick]")
        ax.set_ylim(lo - 10, hi + 10)
        ax.text(1.01, 0.05, f"applied != sent\n(one cycle later)\nin {differ} cycles", transform=ax.transAxes,
                fontsize=7)
        mark_events(ax, events, label=ch == 0)
        ax.grid(alpha=0.3)
        if ch == 0:
            _legend(ax)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"Valve servos: command vs applied ticks — {log.controller} controller, {log.scenario}")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_timing(timing, dt: float, path: Path, events=None, title: str = "") -> Path:
    """Cycle period and EtherCAT round trip: distributions (log counts) and the period over time."""
    fig = plt.figure(figsize=(12, 8), layout="constrained")
    grid = fig.add_gridspec(2, 2)
    ax_p = fig.add_subplot(grid[0, 0])
    ax_r = fig.add_subplot(grid[0, 1])
    ax_t = fig.add_subplot(grid[1, :])
    periods = [v / 1000.0 for v in timing.period_us if v == v]
    if periods:
        ax_p.hist(periods, bins=60, color="tab:blue", log=True)
        ax_p.axvline(dt * 1000, color="black", ls="--", lw=0.8, label=f"nominal {dt * 1000:g} ms")
        _legend(ax_p)
    ax_p.set_xlabel("cycle period [ms]")
    ax_p.set_ylabel("cycles")
    if timing.rtt_us:
        ax_r.hist(timing.rtt_us, bins=60, color="tab:orange", log=True)
        ax_r.set_xlabel("EtherCAT round trip [us]")
    else:
        ax_r.text(0.5, 0.5, "no EtherCAT frames\n(in-process simulation)", ha="center", va="center",
                  transform=ax_r.transAxes)
        ax_r.set_xlabel("EtherCAT round trip")
    ax_t.plot(timing.t, [v / 1000.0 for v in timing.period_us], lw=0.7, color="tab:blue", label="period")
    mark_events(ax_t, events, label=True)
    ax_t.set_xlabel("t [s]")
    ax_t.set_ylabel("period [ms]")
    ax_t.grid(alpha=0.3)
    _legend(ax_t)
    fig.suptitle(title or "Cycle timing")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_plots(log: CycleLog, scenario, out_dir: Path, events=None, timing=None) -> list[Path]:
    stem = f"{log.scenario}_{log.controller}"
    files = [
        plot_cartesian(log, scenario, out_dir / f"{stem}_cartesian.png", events),
        plot_joints(log, out_dir / f"{stem}_joints.png", events),
        plot_tilt(log, out_dir / f"{stem}_theta.png", events),
        plot_valves(log, out_dir / f"{stem}_valves.png", events),
    ]
    if timing is not None:
        files.append(plot_timing(timing, log.dt, out_dir / f"{stem}_timing.png", events,
                                 f"Cycle timing — {log.controller} controller, {log.scenario}"))
    return files
