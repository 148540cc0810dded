"""Thesis-style figures (ch. 7): Cartesian reference vs actual with error, joints, theta_tip."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")        # files only, no display
import matplotlib.pyplot as plt  # noqa: E402

from .log import AXES, CycleLog, task_errors  # noqa: E402


def _auto_mask(log: CycleLog) -> list[bool]:
    return [m == 2 for m in log.columns["mode"]]


def _masked(values, mask):
    return [v if keep else math.nan for v, keep in zip(values, mask)]


def plot_cartesian(log: CycleLog, scenario, path: Path) -> Path:
    c = log.columns
    t = c["t"]
    auto = _auto_mask(log)
    task_t, task_e, task_target = task_errors(log, scenario)
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    for i, a in enumerate(AXES):
        ax = axes[i]
        ax.plot(t, _masked(c[f"{a}_ref"], auto), label=f"{a.upper()}ref (controller, {{s}})", lw=1.2)
        ax.plot(t, c[a], label=f"{a.upper()} measured", lw=1.0)
        if task_target:
            ax.plot(task_t, [p[i] for p in task_target], "--", lw=0.9, label=f"{a.upper()} task (ground)")
            ax.plot(t, c[f"{a}_ground"], ":", lw=0.9, label=f"{a.upper()} true (ground)")
        ax.set_ylabel(f"{a.upper()} [m]")
        ax.legend(loc="upper right", fontsize=7, ncol=2)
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
    ax.legend(loc="upper right", fontsize=7, ncol=3)
    ax.grid(alpha=0.3)
    ax.set_xlabel("t [s]")
    fig.suptitle(f"Cartesian results — {log.controller} controller, {log.scenario} (dt {log.dt * 1000:g} ms)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_joints(log: CycleLog, path: Path) -> Path:
    c = log.columns
    t = c["t"]
    auto = _auto_mask(log)
    fig, axes = plt.subplots(5, 1, figsize=(10, 11), sharex=True)
    units = ["rad", "rad", "rad", "m"]
    for j in range(4):
        ax = axes[j]
        ax.plot(t, _masked(c[f"q{j + 1}_ref"], auto), label=f"q{j + 1}ref", lw=1.2)
        ax.plot(t, c[f"q{j + 1}"], label=f"q{j + 1} measured", lw=1.0)
        ax.plot(t, c[f"q{j + 1}_true"], ":", label=f"q{j + 1} true", lw=0.9)
        ax.set_ylabel(f"q{j + 1} [{units[j]}]")
        ax.legend(loc="upper right", fontsize=7, ncol=3)
        ax.grid(alpha=0.3)
    ax = axes[4]
    for j in range(3):
        ref = _masked(c[f"q{j + 1}_ref"], auto)
        ax.plot(t, [r - m for r, m in zip(ref, c[f"q{j + 1}"])], lw=0.9, label=f"e{j + 1} = q{j + 1}ref - q{j + 1}")
    ax.set_ylabel("joint error [rad]")
    ax.legend(loc="upper right", fontsize=7, ncol=3)
    ax.grid(alpha=0.3)
    ax.set_xlabel("t [s]")
    fig.suptitle(f"Joint results — {log.controller} controller, {log.scenario}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_tilt(log: CycleLog, path: Path) -> Path:
    c = log.columns
    t = c["t"]
    fig, ax = plt.subplots(1, 1, figsize=(10, 3.5))
    ax.plot(t, c["tilt_true_deg"], label="θtip true", lw=1.2)
    ax.plot(t, c["tilt_measured_deg"], label="tilt_deg from the input slave", lw=0.9)
    ax.plot(t, c["tilt_used_deg"], "--", label="θ used by the controller", lw=0.9)
    ax.set_ylabel("θtip [deg]")
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"Tilt — {log.controller} controller, {log.scenario}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_plots(log: CycleLog, scenario, out_dir: Path) -> list[Path]:
    stem = f"{log.scenario}_{log.controller}"
    return [
        plot_cartesian(log, scenario, out_dir / f"{stem}_cartesian.png"),
        plot_joints(log, out_dir / f"{stem}_joints.png"),
        plot_tilt(log, out_dir / f"{stem}_theta.png"),
    ]
