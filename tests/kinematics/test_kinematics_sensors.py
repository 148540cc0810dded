"""Sensor scaling: knuckle linkage (table 2.4, seed-facts 1), ToF, encoder signs."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cranecat import kinematics as kin

# seed-facts 1, "numerical check of q3 against theta_i" (3 decimals, first 4).
SEED_Q3_TABLE = [
    (0.0, -0.0047), (-0.25, 0.329), (-0.5, 0.761), (-0.75, 1.247),
    (-1.0, 1.732), (-1.25, 2.189), (-1.5, 2.619),
]


@pytest.mark.parametrize("encoder3, q3", SEED_Q3_TABLE)
def test_knuckle_q3_matches_the_seed_check_table(encoder3, q3):
    tolerance = 5e-5 if encoder3 == 0.0 else 5e-4
    assert kin.knuckle_q3(encoder3) == pytest.approx(q3, abs=tolerance)


@pytest.mark.parametrize("theta_i_deg, theta_k_deg", [(24.9, 37.4), (134.8, 227.5)])
def test_linkage_matches_thesis_table_2_4_within_0_3_degrees(theta_i_deg, theta_k_deg):
    theta_k = math.degrees(kin.knuckle_theta_k(math.radians(theta_i_deg)))
    assert theta_k == pytest.approx(theta_k_deg, abs=0.3)


def test_cylinder_fully_extended_reads_almost_zero_and_q3_rises_as_encoder_falls():
    assert kin.knuckle_q3(-1e-5) == pytest.approx(-0.0047, abs=5e-5)
    encoders = np.linspace(-2.2, 0.2, 500)
    q3 = [kin.knuckle_q3(e, clamp=False) for e in encoders]
    assert all(a > b for a, b in zip(q3, q3[1:]))


def test_seed_clamp_of_encoder_3():
    low, high = kin.ENCODER3_RANGE
    assert (low, high) == (-1.5, -0.00001)
    assert kin.knuckle_q3(0.3) == kin.knuckle_q3(high)
    assert kin.knuckle_q3(-1.9) == kin.knuckle_q3(low)
    assert kin.knuckle_q3(-1.9, clamp=False) > kin.knuckle_q3(-1.9)


def test_linkage_that_cannot_close_raises():
    with pytest.raises(kin.KnuckleDomainError):
        kin.knuckle_q3(-2.6, clamp=False)


@settings(max_examples=300, deadline=None, database=None, derandomize=True)
@given(st.floats(*kin.KNUCKLE_Q3_RANGE))
def test_knuckle_inverse_round_trip(q3):
    encoder3 = kin.knuckle_encoder3(q3)
    assert -2.2 <= encoder3 <= 0.2
    assert kin.knuckle_q3(encoder3, clamp=False) == pytest.approx(q3, abs=1e-11)


def test_knuckle_inverse_over_the_joint_range_and_outside():
    for q3 in np.linspace(0.15, 2.5, 50):
        assert kin.knuckle_q3(kin.knuckle_encoder3(q3)) == pytest.approx(q3, abs=1e-11)
    with pytest.raises(kin.KnuckleDomainError):
        kin.knuckle_encoder3(4.0)
    with pytest.raises(kin.KnuckleDomainError):
        kin.knuckle_encoder3(math.nan)


def test_tof_scaling_of_the_seed():
    assert kin.tof_to_q4(8.5) == 0.0
    assert kin.tof_to_q4(193.0) == pytest.approx(0.2, abs=1e-15)
    assert kin.tof_to_q4(100.0) == pytest.approx(0.0010840 * 91.5, rel=1e-4)
    assert kin.tof_to_q4(0.0) < 0.0            # not clamped, as the PLC
    for q4 in (0.0, 0.05, 0.1234, 0.2):
        assert kin.tof_to_q4(kin.q4_to_tof(q4)) == pytest.approx(q4, abs=1e-15)


def test_encoder_signs():
    assert kin.slew_from_encoder(0.3) == -0.3
    assert kin.boom_from_encoder(-0.7) == 0.7
    assert kin.encoder_from_slew(kin.slew_from_encoder(0.25)) == 0.25
    assert kin.encoder_from_boom(kin.boom_from_encoder(0.25)) == 0.25


def test_all_joints_from_sensors_and_back():
    q = kin.joints_from_sensors(0.2, -0.4, -0.75, 100.0)
    assert q[0] == -0.2 and q[1] == 0.4
    assert q[2] == pytest.approx(1.247, abs=5e-4)
    assert q[3] == pytest.approx(kin.tof_to_q4(100.0))
    readings = kin.sensors_from_joints(*q)
    np.testing.assert_allclose(readings, (0.2, -0.4, -0.75, 100.0), atol=1e-10)


def test_knuckle_table_stays_within_its_stated_error_over_the_encoder_range():
    low, high = kin.ENCODER3_RANGE
    # Dense (about 20 points per table interval, off the knots) and beyond both clamp ends.
    worst = max(abs(kin.knuckle_q3_table(e) - kin.knuckle_q3(e))
                for e in np.linspace(low - 0.2, high + 0.2, 45_001))
    assert worst <= kin.KNUCKLE_TABLE_ERROR_RAD
    assert worst > kin.KNUCKLE_TABLE_ERROR_RAD / 10      # the stated bound is tight, not vacuous
    knot = low + 1000 * (high - low) / kin.KNUCKLE_TABLE_INTERVALS
    for e in (low, high, knot):
        assert kin.knuckle_q3_table(e) == pytest.approx(kin.knuckle_q3(e), abs=1e-12)
