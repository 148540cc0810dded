"""Both controllers accept any decoded input record: no exception, Idle on an unusable one."""
from __future__ import annotations

import math
import struct

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cranecat.control import IDLE, MANUAL, OperatorInput, make_controller
from cranecat.control.base import sensor_fault
from cranecat.pdo import codec
from control_helpers import Q0, record

TX = codec("input_slave", "tx")
REALS = [f["name"] for f in TX.fields if f["type"] == "REAL"]
OPERATORS = st.builds(OperatorInput, manual=st.booleans(), auto=st.booleans(),
                      joystick_raw=st.tuples(*[st.integers(0, 32767)] * 4), path_mode=st.booleans(),
                      start_path=st.booleans(), heave=st.booleans())
#: Wire bytes of any kind, decoded as the bus would (all-0xFF = NaN everywhere, denormals, ...).
FRAMES = st.one_of(st.binary(min_size=TX.size, max_size=TX.size), st.just(b"\xff" * TX.size),
                   st.just(bytes(TX.size)))
ODD_FLOATS = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32),
                       st.sampled_from([math.nan, math.inf, -math.inf, 1e38, -1e38, 8191.0, -0.0]))


def _settled(name: str):
    """A controller in Auto on a healthy crane, so that a bad record hits the Auto path."""
    c = make_controller(name)
    op = OperatorInput(auto=True)
    for k in range(5):
        c.step({"input_slave": record(Q0, k), "output_slave": None}, op, k * 0.01)
    return c


def _check(out, rec):
    assert len(out.counts) == 6 and all(isinstance(n, int) for n in out.counts)
    if rec is not None and sensor_fault(rec) is not None:
        assert out.mode in (IDLE, MANUAL) and not out.sensors_ok


@pytest.mark.parametrize("name", ["cranecat", "seed"])
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(frames=st.lists(FRAMES, min_size=1, max_size=6), op=OPERATORS)
def test_any_decoded_frame_is_accepted(name, frames, op):
    c = _settled(name)
    for k, raw in enumerate(frames):
        rec = TX.decode_fast(raw)
        _check(c.step({"input_slave": rec, "output_slave": None}, op, 0.05 + k * 0.01), rec)


@pytest.mark.parametrize("name", ["cranecat", "seed"])
@settings(max_examples=150, deadline=None)
@given(field=st.sampled_from(REALS), value=ODD_FLOATS, healthy=st.booleans(), op=OPERATORS)
def test_one_odd_value_in_a_good_record(name, field, value, healthy, op):
    c = _settled(name)
    rec = record(Q0, 10, **{field: value})
    rec["health"] = 0x3F if healthy else 0
    _check(c.step({"input_slave": rec, "output_slave": None}, op, 0.1), rec)
    # And the next good record is accepted again.
    _check(c.step({"input_slave": record(Q0, 11), "output_slave": None}, op, 0.11), None)


@pytest.mark.parametrize("name", ["cranecat", "seed"])
@pytest.mark.parametrize("field,value", [("encoder3_rad", math.nan), ("encoder1_rad", math.inf),
                                         ("encoder2_rad", -math.inf), ("tof_mm", math.nan)])
def test_the_reported_values_idle_an_auto_controller(name, field, value):
    c = _settled(name)
    out = c.step({"input_slave": record(Q0, 10, **{field: value})}, OperatorInput(auto=True), 0.1)
    assert out.mode == IDLE and not out.sensors_ok


def test_all_ff_frame_decodes_to_nan_and_is_a_sensor_fault():
    rec = TX.decode_fast(b"\xff" * TX.size)
    assert math.isnan(rec["encoder1_rad"])
    assert sensor_fault(rec) == "encoder1_rad=nan"
    assert sensor_fault(record(Q0, 1)) is None
    assert struct.unpack("<f", b"\xff" * 4)[0] != struct.unpack("<f", b"\xff" * 4)[0]
