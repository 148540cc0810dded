"""Small vector helpers for the heave frames and the workspace box (scalar, no numpy)."""
from __future__ import annotations

import math

Vec3 = tuple[float, float, float]


def rot_y(theta: float, v: Vec3) -> Vec3:
    """Ry(theta) v with Ry = [[c, 0, s], [0, 1, 0], [-s, 0, c]] (seed FB_Genr1b)."""
    c, s = math.cos(theta), math.sin(theta)
    return c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2]


def limit_to_box(v: Vec3, p: Vec3, box: tuple[tuple[float, float], ...]) -> Vec3:
    """Workspace rule: at/over a max, drop velocity >= 0 on that axis; at/under a min, <= 0."""
    out = list(v)
    for i, (lo, hi) in enumerate(box):
        if p[i] >= hi and out[i] >= 0.0:
            out[i] = 0.0
        elif p[i] <= lo and out[i] <= 0.0:
            out[i] = 0.0
    return out[0], out[1], out[2]


def limit_to_end_stops(u: list[float], q: tuple[float, ...], limits: tuple[tuple[float, float], ...]) -> list[float]:
    """Joint end stops: at/below min pass only u > 0, at/above max only u < 0."""
    out = list(u)
    for i, (lo, hi) in enumerate(limits):
        if q[i] <= lo and out[i] <= 0.0:
            out[i] = 0.0
        elif q[i] >= hi and out[i] >= 0.0:
            out[i] = 0.0
    return out
