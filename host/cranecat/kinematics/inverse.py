"""3-DOF position inverse kinematics at the measured telescope length.

What the seed solved: IKinSpace on the five-joint chain [S1, S2, S3, S5, S6] with q4
frozen inside M, target rotation = identity, start (q1, q2, q3, -(q2+q3), -q1).  The
chain's rotation is Rz(q1) Ry(q2 + q3 + q5) Rz(q6) and both dummy axes pass through
the tool point, so:

* the start already has the target rotation, its twist error is (0, 0, 0, x - p(q));
* J5 has full column rank and (0, dp) lies in its range, so pinv(J5) gives the exact
  solution: dq1..3 = J_p^-1 dp, dq5 = -(dq2 + dq3), dq6 = -dq1 - the rotation stays
  the identity and every iterate is a plain 3-DOF position Newton step.

``inverse_fast`` therefore runs that Newton iteration in scalar form (the 3x3 position
Jacobian inverts in closed form: the slew row decouples, the boom plane is 2x2), with
IKinSpace's stopping rule |x - p(q)| <= 1e-7 m and its 20-iteration limit, and so lands
on the same solution as IKinSpace from q_now.  ``exact=True`` iterates on to machine
precision.  The closed-form solutions (up to four mod 2 pi):

* slew: [x, y] = Rz(q1) [rho, l4], rho = +-sqrt(x^2 + y^2 - l4^2) (reach forward or
  back over the column);
* boom plane: a two-link elbow with links l3 and D = |(l5 + q4, l6)|, elbow up/down;

decide reachability before iterating, and replace the Newton answer where the seed's
would fail (no convergence or a singular step): then the solution nearest q_now is
returned.  ``branch="nearest"`` always picks that one.  Each angle is reported in the
2 pi turn next to q_now (Newton may wander a full turn off; same pose).

Failure raises ``OutOfReach`` (an ``IKError``, a ``ValueError``); a result is never
NaN.  Joint ranges are not enforced here - the controller's end stops handle them.
"""
from __future__ import annotations

from cranecat.errors import InputError
import math
from typing import NoReturn, Sequence

from .geometry import L1, L2, L3, L4, L5, L6

_TWO_PI = 2.0 * math.pi
# Rounding slack on the elbow cosine and the slew offset, so targets built by forward()
# at full stretch or exactly on the l4 circle still solve (well under a micrometre).
_REACH_SLACK = 1e-12

_atan2 = math.atan2
_acos = math.acos
_sqrt = math.sqrt
_sin = math.sin
_cos = math.cos
_remainder = math.remainder
_isfinite = math.isfinite


class IKError(InputError, ValueError):
    """Inverse kinematics has no usable answer."""


class OutOfReach(IKError):
    """Target outside the workspace at the current telescope length.

    ``target`` is the requested (x, y, z); ``reason`` says which constraint failed.
    """

    def __init__(self, target: tuple[float, float, float], reason: str):
        self.target = target
        self.reason = reason
        x, y, z = target
        super().__init__(f"target ({x:.6g}, {y:.6g}, {z:.6g}) m out of reach: {reason}")


class NonFiniteInput(IKError):
    """A target or joint value was NaN or infinite."""


SEED_POSITION_TOLERANCE = 1e-7   # IKinSpace ev of the seed (m)
SEED_MAX_ITERATIONS = 20          # modern-robotics IKinSpace; the PLC port allowed 50
# Below these the Newton step is singular (tool on the slew axis; arm stretched or
# folded flat) and pinv would take a least-squares step instead.
_MIN_RADIUS = 1e-9
_MIN_ELBOW_DETERMINANT = 1e-12
_EXACT_EXTRA_STEPS = 4
_SEED_TOLERANCE_SQ = SEED_POSITION_TOLERANCE * SEED_POSITION_TOLERANCE


def inverse_fast(
    x: float, y: float, z: float,
    q1_now: float, q2_now: float, q3_now: float, q4: float,
    exact: bool = False,
) -> tuple[float, float, float]:
    """(q1, q2, q3) placing the tool at (x, y, z) with the telescope at ``q4``.

    Scalar fast path of the seed's IKinSpace from q_now (see module doc); raises
    ``OutOfReach`` or ``NonFiniteInput``.
    """
    if not (_isfinite(q1_now) and _isfinite(q2_now) and _isfinite(q3_now)):
        raise NonFiniteInput(f"q_now = ({q1_now}, {q2_now}, {q3_now}) is not finite")
    _check_reachable(x, y, z, q4)

    arm = L5 + q4
    q1, q2, q3 = q1_now, q2_now, q3_now
    steps = 0
    while True:
        step = _newton_step(x, y, z, q1, q2, q3, arm)
        if step is None:
            break                       # singular: pinv would go least-squares
        dq1, dq2, dq3, error_sq = step
        if error_sq <= _SEED_TOLERANCE_SQ:
            if exact:
                q1, q2, q3 = _polish(x, y, z, q1, q2, q3, arm, step)
            # Report each angle in the turn next to the current one.
            return (
                q1_now - _remainder(q1_now - q1, _TWO_PI),
                q2_now - _remainder(q2_now - q2, _TWO_PI),
                q3_now - _remainder(q3_now - q3, _TWO_PI),
            )
        if steps == SEED_MAX_ITERATIONS:
            break
        q1 += dq1
        q2 += dq2
        q3 += dq3
        steps += 1
    # Where the seed's IK would report failure, take the nearest exact solution.
    return inverse_nearest_fast(x, y, z, q1_now, q2_now, q3_now, q4)


def _newton_step(x, y, z, q1, q2, q3, arm):
    """(dq1, dq2, dq3, |e|^2) of the position Newton step at q, None if singular.

    dq = J_p^-1 e, solved in slew coordinates: the tangential row gives dq1, the
    radial and vertical rows a 2x2 system in dq2, dq3.
    """
    c1, s1 = _cos(q1), _sin(q1)
    c2, s2 = _cos(q2), _sin(q2)
    phi = q2 + q3
    c_phi, s_phi = _cos(phi), _sin(phi)
    rho = -L2 + L3 * c2 + arm * c_phi - L6 * s_phi
    ex = x - (rho * c1 - L4 * s1)
    ey = y - (rho * s1 + L4 * c1)
    ez = z - (L1 - L3 * s2 - arm * s_phi - L6 * c_phi)
    a3 = -arm * s_phi - L6 * c_phi      # d(rho)/dq3
    b3 = -arm * c_phi + L6 * s_phi      # dz/dq3
    a2 = a3 - L3 * s2
    b2 = b3 - L3 * c2
    det = a2 * b3 - a3 * b2             # = -l3 D sin(q3 + tool offset)
    if -_MIN_RADIUS < rho < _MIN_RADIUS or -_MIN_ELBOW_DETERMINANT < det < _MIN_ELBOW_DETERMINANT:
        return None
    dq1 = (ey * c1 - ex * s1) / rho
    radial = ex * c1 + ey * s1 + L4 * dq1
    return dq1, (b3 * radial - a3 * ez) / det, (a2 * ez - b2 * radial) / det, ex * ex + ey * ey + ez * ez


def _polish(x, y, z, q1, q2, q3, arm, step):
    """Newton on from a converged iterate until rounding noise (exact=True)."""
    dq1, dq2, dq3, error_sq = step
    for _ in range(_EXACT_EXTRA_STEPS):
        if error_sq == 0.0:
            break
        trial = (q1 + dq1, q2 + dq2, q3 + dq3)
        step = _newton_step(x, y, z, *trial, arm)
        if step is None or step[3] >= error_sq:
            break
        q1, q2, q3 = trial
        dq1, dq2, dq3, error_sq = step
    return q1, q2, q3


def inverse_nearest_fast(
    x: float, y: float, z: float,
    q1_now: float, q2_now: float, q3_now: float, q4: float,
) -> tuple[float, float, float]:
    """Closed-form solution nearest (q1_now, q2_now, q3_now), Euclidean in radians."""
    if not (_isfinite(q1_now) and _isfinite(q2_now) and _isfinite(q3_now)):
        raise NonFiniteInput(f"q_now = ({q1_now}, {q2_now}, {q3_now}) is not finite")
    # The candidates of _candidates(), in the same order, with a slew branch skipped when its
    # q1 distance alone is no better than the best so far (distance = d1^2 + d2^2 + d3^2 >=
    # d1^2 in floating point too: adding non-negative terms never rounds below), so the
    # result is exactly the full search's at a fraction of the trigonometry.
    rhos, heading, height, tool_link, tool_offset, link_term, inv_link_product = _plane(x, y, z, q4)
    best = None
    best_distance = math.inf
    for rho in rhos:
        q1 = heading - _atan2(L4, rho)
        # Take each angle in the 2 pi turn next to the current one.
        d1 = -_remainder(q1_now - q1, _TWO_PI)
        d1_sq = d1 * d1
        if d1_sq >= best_distance:
            continue
        reach = rho + L2
        elbows = _elbow_angles(reach, height, link_term, inv_link_product)
        if not elbows:
            continue
        direction = _atan2(height, reach)
        for elbow in elbows:
            d3 = -_remainder(q3_now - (elbow - tool_offset), _TWO_PI)
            d3_sq = d3 * d3
            # An elbow branch that is no better on q1 and q3 alone is skipped before its q2
            # (atan2, sin, cos): (d1^2 + d2^2) + d3^2 >= d1^2 + d3^2 in floating point too
            # (rounding is monotonic), so the result is exactly the full search's.
            if d1_sq + d3_sq >= best_distance:
                continue
            q2 = direction - _atan2(tool_link * _sin(elbow), L3 + tool_link * _cos(elbow))
            d2 = -_remainder(q2_now - q2, _TWO_PI)
            distance = d1_sq + d2 * d2 + d3_sq
            if distance < best_distance:
                best_distance = distance
                best = (q1_now + d1, q2_now + d2, q3_now + d3)
    if best is None:
        _raise_unreachable(x, y, z, q4, "outside the reach of boom and jib")
    return best


def inverse(
    x: Sequence[float],
    q_now: Sequence[float],
    *,
    branch: str = "newton",
    exact: bool = False,
) -> tuple[float, float, float]:
    """(q1, q2, q3) reaching tool point ``x`` in {s} at the measured q4 = q_now[3].

    ``q_now`` = measured (q1, q2, q3, q4).  ``branch="newton"``: the solution the
    seed's IKinSpace from q_now converges to (to its 1e-7 m tolerance, or exactly with
    ``exact=True``); ``branch="nearest"``: the exact solution nearest q_now.
    Raises ``OutOfReach`` when the target cannot be reached at this q4.
    """
    tx, ty, tz = (float(v) for v in x)
    q1, q2, q3, q4 = (float(v) for v in q_now[:4])
    if branch == "newton":
        return inverse_fast(tx, ty, tz, q1, q2, q3, q4, exact)
    if branch == "nearest":
        return inverse_nearest_fast(tx, ty, tz, q1, q2, q3, q4)
    raise ValueError(f"branch must be 'newton' or 'nearest', not {branch!r}")


def inverse_solutions(x: Sequence[float], q4: float) -> list[tuple[float, float, float]]:
    """Every (q1, q2, q3) reaching ``x`` at telescope ``q4``, angles in [-pi, pi].

    For diagnostics and tests; raises ``OutOfReach`` like ``inverse``.
    """
    tx, ty, tz = (float(v) for v in x)
    solutions = [tuple(_remainder(a, _TWO_PI) for a in c) for c in _candidates(tx, ty, tz, q4)]
    if not solutions:
        _raise_unreachable(tx, ty, tz, q4, "outside the reach of boom and jib")
    return solutions  # type: ignore[return-value]


def _candidates(x: float, y: float, z: float, q4: float) -> list[tuple[float, float, float]]:
    """Raw solutions: slew branch (+rho, -rho) x elbow (+, -); duplicates dropped."""
    rhos, heading, height, tool_link, tool_offset, link_term, inv_link_product = _plane(x, y, z, q4)
    found = []
    for rho in rhos:
        q1 = heading - _atan2(L4, rho)
        reach = rho + L2
        elbows = _elbow_angles(reach, height, link_term, inv_link_product)
        if not elbows:
            continue
        direction = _atan2(height, reach)
        for elbow in elbows:
            # Two-link elbow: q3 + tool_offset is the elbow angle between l3 and D.
            q2 = direction - _atan2(tool_link * _sin(elbow), L3 + tool_link * _cos(elbow))
            found.append((q1, q2, elbow - tool_offset))
    return found


def _plane(x: float, y: float, z: float, q4: float):
    """What every branch shares: slew radii (+rho, -rho), heading of the target, and the boom
    plane's two-link terms (links l3 and D = |(l5 + q4, l6)|)."""
    radial_sq = x * x + y * y - L4 * L4
    if not radial_sq >= -_REACH_SLACK * L4 * L4:     # also catches NaN
        _raise_unreachable(x, y, z, q4, "closer to the slew axis than the l4 offset")
    rho_abs = _sqrt(radial_sq) if radial_sq > 0.0 else 0.0
    arm = L5 + q4
    tool_link = _sqrt(arm * arm + L6 * L6)
    return ((rho_abs, -rho_abs) if rho_abs > 0.0 else (0.0,),
            _atan2(y, x),
            L1 - z,                     # boom-plane "up" is -z: +q2 lowers the boom
            tool_link,
            _atan2(L6, arm),            # angle of the tool point off the telescope line
            L3 * L3 + tool_link * tool_link,
            0.5 / (L3 * tool_link))


def _elbow_angles(reach: float, height: float, link_term: float, inv_link_product: float):
    """Elbow angles (up, down) reaching (reach, height) in the boom plane; () if out of reach."""
    elbow_cos = (reach * reach + height * height - link_term) * inv_link_product
    if not -1.0 - _REACH_SLACK <= elbow_cos <= 1.0 + _REACH_SLACK:
        return ()       # also catches NaN (e.g. q4 not finite)
    if elbow_cos >= 1.0:
        return (0.0,)
    if elbow_cos <= -1.0:
        return (math.pi,)
    elbow = _acos(elbow_cos)
    return elbow, -elbow


def _check_reachable(x: float, y: float, z: float, q4: float) -> None:
    """Raise unless one slew branch puts the target within the elbow's reach."""
    radial_sq = x * x + y * y - L4 * L4
    if not radial_sq >= -_REACH_SLACK * L4 * L4:     # also catches NaN
        _raise_unreachable(x, y, z, q4, "closer to the slew axis than the l4 offset")
    rho_abs = _sqrt(radial_sq) if radial_sq > 0.0 else 0.0
    arm = L5 + q4
    tool_link_sq = arm * arm + L6 * L6
    height = L1 - z
    # |joint 2 -> target|^2 must lie in [(l3 - D)^2, (l3 + D)^2] on some branch.
    span = 2.0 * L3 * _sqrt(tool_link_sq) * (1.0 + _REACH_SLACK)
    base = L3 * L3 + tool_link_sq
    for rho in (rho_abs, -rho_abs):
        reach = rho + L2
        distance_sq = reach * reach + height * height
        if base - span <= distance_sq <= base + span:
            return
    _raise_unreachable(x, y, z, q4, "outside the reach of boom and jib")


def _raise_unreachable(x: float, y: float, z: float, q4: float, reason: str) -> NoReturn:
    if not (_isfinite(x) and _isfinite(y) and _isfinite(z) and _isfinite(q4)):
        raise NonFiniteInput(f"target ({x}, {y}, {z}) at q4 = {q4} is not finite")
    raise OutOfReach((x, y, z), f"{reason} (q4 = {q4:.4f} m)")
