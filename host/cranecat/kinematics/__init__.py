"""cranecat.kinematics: kinematics of the 1:14 knuckle-boom crane (thesis ch. 2).

Units: metres, radians, seconds.  q = (q1 slew, q2 boom, q3 knuckle, q4 telescope
extension).  Each numpy function has a scalar ``*_fast`` twin (math only, tuples) for
the 10 ms control loop; the tests hold both against modern-robotics.

``inverse`` follows the seed's IKinSpace from q_now (same iterates, same 1e-7 m
stopping rule, so the same solution branch) and falls back to the closed-form solution
nearest q_now where that would fail.

Failure: ``inverse``/``combined`` raise ``OutOfReach`` (subclass of ``IKError``, a
``ValueError``) when the target cannot be reached at the measured q4, and
``NonFiniteInput`` for NaN/inf input; they never return NaN.
"""
from .combined import combined, combined_fast, pinv_joint_rates_fast, telescope_rate_fast
from .forward import (
    dh_table,
    forward,
    forward_dh,
    forward_dh_transform,
    forward_transform,
    forward_xyz,
    home_transform,
    six_joints,
)
from .frames import R2A, crane_to_frame, crane_to_frame_xyz, frame_to_crane, frame_to_crane_xyz, rot_y
from .geometry import L1, L2, L3, L4, L5, L6, Q1_RANGE, Q2_RANGE, Q3_RANGE, Q4_RANGE
from .inverse import (
    SEED_MAX_ITERATIONS,
    SEED_POSITION_TOLERANCE,
    IKError,
    NonFiniteInput,
    OutOfReach,
    inverse,
    inverse_fast,
    inverse_nearest_fast,
    inverse_solutions,
)
from .jacobian import space_jacobian
from .sensors import (
    ENCODER3_RANGE,
    KNUCKLE_Q3_RANGE,
    KNUCKLE_TABLE_ERROR_RAD,
    KNUCKLE_TABLE_INTERVALS,
    KnuckleDomainError,
    boom_from_encoder,
    encoder_from_boom,
    encoder_from_slew,
    joints_from_sensors,
    knuckle_encoder3,
    knuckle_q3,
    knuckle_q3_table,
    knuckle_theta_k,
    q4_to_tof,
    sensors_from_joints,
    slew_from_encoder,
    tof_to_q4,
)

__all__ = [
    "L1", "L2", "L3", "L4", "L5", "L6", "Q1_RANGE", "Q2_RANGE", "Q3_RANGE", "Q4_RANGE", "R2A",
    "ENCODER3_RANGE", "KNUCKLE_Q3_RANGE", "KNUCKLE_TABLE_ERROR_RAD", "KNUCKLE_TABLE_INTERVALS",
    "IKError", "OutOfReach", "NonFiniteInput", "KnuckleDomainError",
    "forward", "forward_xyz", "forward_transform", "forward_dh", "forward_dh_transform",
    "dh_table", "home_transform", "six_joints",
    "space_jacobian",
    "inverse", "inverse_fast", "inverse_nearest_fast", "inverse_solutions",
    "SEED_POSITION_TOLERANCE", "SEED_MAX_ITERATIONS",
    "combined", "combined_fast", "pinv_joint_rates_fast", "telescope_rate_fast",
    "knuckle_q3", "knuckle_q3_table", "knuckle_encoder3", "knuckle_theta_k",
    "tof_to_q4", "q4_to_tof",
    "slew_from_encoder", "encoder_from_slew", "boom_from_encoder", "encoder_from_boom",
    "joints_from_sensors", "sensors_from_joints",
    "frame_to_crane", "crane_to_frame", "frame_to_crane_xyz", "crane_to_frame_xyz", "rot_y",
]
