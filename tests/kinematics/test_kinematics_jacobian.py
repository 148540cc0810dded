"""Space Jacobian vs JacobianSpace; closed-form pinv rates and combined() vs numpy pinv."""
import math

import numpy as np
import pytest

from cranecat import kinematics as kin
from kinematics_reference import (
    jacobian_seed,
    jacobian_thesis,
    random_configurations,
    seed_ik_limit,
    seed_q4_rate,
)


def test_thousand_random_jacobians_match_jacobianspace():
    rng = np.random.default_rng(11)
    worst = worst_seed = 0.0
    for q in random_configurations(rng, 1000):
        worst = max(worst, np.abs(kin.space_jacobian(q) - jacobian_thesis(q)).max())
        worst_seed = max(worst_seed, np.abs(kin.space_jacobian(q, seed_axes=True) - jacobian_seed(q)).max())
    assert worst < 1e-14
    assert worst_seed < 1e-14


def test_jacobian_with_explicit_dummy_angles():
    q6 = np.array([0.4, -0.3, 1.1, 0.12, 0.9, -1.4])
    np.testing.assert_allclose(kin.space_jacobian(q6), jacobian_thesis(q6), atol=1e-14)


def test_jacobian_has_rank_five_and_no_x_rotation_about_the_telescope():
    rng = np.random.default_rng(3)
    for q in random_configurations(rng, 20):
        jac = kin.space_jacobian(q)
        assert np.linalg.matrix_rank(jac) == 5
        telescope_x = np.array([math.cos(q[0]), math.sin(q[0]), 0.0])
        np.testing.assert_allclose(telescope_x @ jac[:3], 0.0, atol=1e-15)


@pytest.mark.parametrize("seed_axes", [False, True])
def test_closed_form_pinv_rates_equal_numpy_pinv(seed_axes):
    rng = np.random.default_rng(17 + seed_axes)
    worst = 0.0
    for q in random_configurations(rng, 1000):
        velocity = rng.uniform(-0.05, 0.05, 3)
        reference = np.linalg.pinv(kin.space_jacobian(q, seed_axes=seed_axes)) @ np.r_[0, 0, 0, velocity]
        rates = np.array(kin.pinv_joint_rates_fast(*q, *velocity, seed_axes))
        worst = max(worst, np.abs(rates - reference).max())
    assert worst < 1e-9


def test_pinv_rates_reproduce_the_velocity_exactly():
    # (0, 0, 0, v) is in the range of J_s, so pinv gives an exact joint rate.
    q = (0.2, -0.4, 1.3, 0.07)
    rates = np.array(kin.pinv_joint_rates_fast(*q, 0.01, -0.02, 0.015))
    np.testing.assert_allclose(kin.space_jacobian(q) @ rates, [0, 0, 0, 0.01, -0.02, 0.015], atol=1e-15)


def test_near_the_slew_axis_falls_back_to_numeric_pinv():
    # Jib folded back so the tool point sits over the column: rho = 0 exactly.
    q2, q4 = 0.3, 0.0

    def rho(q3_):
        return -kin.L2 + kin.L3 * math.cos(q2) + kin.L5 * math.cos(q2 + q3_) - kin.L6 * math.sin(q2 + q3_)

    lo, hi = 2.5, 3.3
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rho(mid) > 0 else (lo, mid)
    q = (0.1, q2, lo, q4)
    reference = np.linalg.pinv(kin.space_jacobian(q)) @ np.r_[0, 0, 0, 0.01, 0.0, 0.0]
    rates = kin.pinv_joint_rates_fast(*q, 0.01, 0.0, 0.0)
    assert all(math.isfinite(r) for r in rates)
    np.testing.assert_allclose(rates, reference, rtol=1e-9, atol=1e-12)


def test_combined_fast_equals_numpy_combined_and_seed_formula():
    rng = np.random.default_rng(23)
    worst_q = worst_rate = worst_seed = 0.0
    for q in random_configurations(rng, 1000):
        target = kin.forward(q + np.r_[rng.normal(0, 0.01, 3), 0.0])
        velocity = rng.uniform(-0.02, 0.02, 3)
        slow = kin.combined(q, target, velocity, 1.0, 1.0)
        fast = kin.combined_fast(*q, *target, *velocity, 1.0, 1.0)
        worst_q = max(worst_q, max(abs(a - b) for a, b in zip(slow[:3], fast[:3])))
        worst_rate = max(worst_rate, abs(slow[3] - fast[3]))
        seed = kin.combined_fast(*q, *target, *velocity, 1.0, 1.0, seed_axes=True)
        worst_seed = max(worst_seed, abs(seed[3] - seed_q4_rate(q, velocity)))
    assert worst_q == 0.0       # both call the same position IK
    assert worst_rate < 1e-9
    assert worst_seed < 1e-9


def test_combined_position_part_is_the_seed_ik():
    q = np.array([0.3, -0.2, 1.2, 0.1])
    target = kin.forward(q + np.r_[0.002, -0.001, 0.003, 0.0])
    reference, ok = seed_ik_limit(target, q)
    assert ok
    result = kin.combined(q, target, (0.0, 0.0, 0.0), 1.0, 1.0)
    np.testing.assert_allclose(result[:3], reference[:3], atol=1e-9)
    assert result[3] == 0.0


def test_direction_gains_scale_extension_and_retraction_separately():
    q = (0.0, -0.3, 1.5, 0.1)
    outward = (math.cos(-0.3 + 1.5) * 0.02, 0.0, -math.sin(-0.3 + 1.5) * 0.02)
    raw_out = kin.telescope_rate_fast(*q, *outward, 1.0, 1.0)
    raw_in = kin.telescope_rate_fast(*q, *(-v for v in outward), 1.0, 1.0)
    assert raw_out > 0.0 > raw_in
    assert raw_out == pytest.approx(-raw_in, rel=1e-12)
    assert kin.telescope_rate_fast(*q, *outward, 0.5, 10.0) == pytest.approx(0.5 * raw_out, rel=1e-15)
    assert kin.telescope_rate_fast(*q, *(-v for v in outward), 0.5, 10.0) == pytest.approx(10.0 * raw_in, rel=1e-15)
    x = kin.forward(q)
    assert kin.combined(q, x, outward, 0.5, 10.0)[3] == pytest.approx(0.5 * raw_out, rel=1e-9)


def test_velocity_along_the_telescope_is_shared_with_the_arm():
    # pinv spreads the motion over all joints: the telescope takes part, not all.
    q = (0.0, -0.3, 1.5, 0.1)
    phi = q[1] + q[2]
    speed = 0.02
    rate = kin.telescope_rate_fast(*q, speed * math.cos(phi), 0.0, -speed * math.sin(phi), 1.0, 1.0)
    assert 0.0 < rate < speed


def test_combined_reports_out_of_reach():
    q = (0.0, 0.0, 1.0, 0.0)
    with pytest.raises(kin.OutOfReach):
        kin.combined(q, (1.0, 0.0, 0.15), (0.0, 0.0, 0.0), 1.0, 1.0)
    with pytest.raises(kin.OutOfReach):
        kin.combined_fast(*q, 1.0, 0.0, 0.15, 0.0, 0.0, 0.0, 1.0, 1.0)


def test_non_finite_velocity_or_pose_raises_instead_of_returning_nan():
    q = (0.0, -0.3, 1.5, 0.1)
    with pytest.raises(kin.NonFiniteInput):
        kin.telescope_rate_fast(*q, math.nan, 0.0, 0.0, 1.0, 1.0)
    with pytest.raises(kin.NonFiniteInput):
        kin.telescope_rate_fast(0.0, math.nan, 1.5, 0.1, 0.01, 0.0, 0.0, 1.0, 1.0)
    with pytest.raises(kin.NonFiniteInput):
        kin.combined(q, kin.forward(q), (0.0, math.inf, 0.0), 1.0, 1.0)
