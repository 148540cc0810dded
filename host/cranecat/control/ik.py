"""Position IK as a controller uses it: nearest branch, no jumps to far branches, and the
nearest reachable point when the target is out of reach (what a Newton/pinv iteration
drifts to: the arm stretched toward the target)."""
from __future__ import annotations

import math

from cranecat.kinematics import IKError, inverse_fast
from cranecat.kinematics.inverse import inverse_nearest_fast
from cranecat.kinematics.geometry import L1, L2, L3, L4, L5, L6

# A Newton iteration started at the measured joints does not reach a branch this far away
# (e.g. reaching backwards over the column when the forward target is out of reach).
MAX_BRANCH_JUMP_RAD = 1.0
STRETCH = 0.9995          # fraction of full reach used for an unreachable target


def solve(target: tuple[float, float, float], q: tuple[float, float, float, float],
          solver=inverse_fast) -> tuple[tuple[float, float, float], bool]:
    """(q1, q2, q3) reaching target at q4 = q[3], and whether the target itself was reached.

    `solver` = inverse_fast (the seed's Newton from the measured joints, default) or
    inverse_nearest_fast (closed form, nearest branch: the same point, exact and faster).
    """
    x, y, z = target
    q1, q2, q3, q4 = q
    try:
        solution = solver(x, y, z, q1, q2, q3, q4)
        if _near(solution, q):
            return solution, True
    except IKError:
        pass
    stretched = _toward_reach(target, q4)
    if stretched is not None:
        try:
            solution = solver(*stretched, q1, q2, q3, q4)
            if _near(solution, q):
                return solution, False
        except IKError:
            pass
    raise IKError(f"no joint solution near the measured pose for target {target}")


def _near(solution, q) -> bool:
    """Every joint of `solution` within MAX_BRANCH_JUMP_RAD of the measured one."""
    return (abs(solution[0] - q[0]) <= MAX_BRANCH_JUMP_RAD and abs(solution[1] - q[1]) <= MAX_BRANCH_JUMP_RAD
            and abs(solution[2] - q[2]) <= MAX_BRANCH_JUMP_RAD)


def _toward_reach(target, q4: float):
    """Target pulled along the boom-pivot ray to just inside full reach at this q4."""
    x, y, z = target
    horizontal_sq = x * x + y * y - L4 * L4
    if horizontal_sq <= 0.0:
        return None
    rho = math.sqrt(horizontal_sq)
    dr, dz = rho + L2, z - L1
    distance = math.hypot(dr, dz)
    reach = (L3 + math.hypot(L5 + q4, L6)) * STRETCH
    if distance <= reach or distance == 0.0:
        return None
    scale = reach / distance
    rho_new = dr * scale - L2
    z_new = dz * scale + L1
    # Keep the slew angle: rotate (rho, l4) by the same q1 as the original target.
    q1 = math.atan2(y, x) - math.atan2(L4, rho)
    c1, s1 = math.cos(q1), math.sin(q1)
    return rho_new * c1 - L4 * s1, rho_new * s1 + L4 * c1, z_new


__all__ = ["solve", "inverse_fast", "inverse_nearest_fast"]
