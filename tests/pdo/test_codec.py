"""cranecat.pdo: contract API, known numbers, fast path == construct path."""
from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cranecat.pdo import PdoLengthError, PdoValueError, codec, device_info, servo_limits

PDOS = [("input_slave", "tx"), ("input_slave", "rx"), ("output_slave", "rx"), ("output_slave", "tx")]


def _same(a: dict, b: dict) -> bool:
    """Record equality where NaN equals NaN and key order matters."""
    if list(a) != list(b):
        return False
    for k in a:
        x, y = a[k], b[k]
        if type(x) is not type(y):
            return False
        if isinstance(x, float) and math.isnan(x) and math.isnan(y):
            continue
        if x != y:
            return False
    return True


def test_sizes_and_identities_match_the_contract():
    assert [codec(*p).size for p in PDOS] == [54, 2, 14, 20]
    assert device_info("input_slave") == {
        "name": "CRANECAT_INPUT", "vendor_id": 0x079A, "product_code": 0x0CC00001, "revision": 0x00010000,
        "tx_size": 54, "rx_size": 2, "position": 1}
    assert device_info("output_slave")["position"] == 0
    assert device_info("output_slave")["product_code"] == 0x0CC00002


def test_servo_limits_in_channel_order():
    assert servo_limits() == [
        ("servo_slew", 250, 450, 350), ("servo_jib", 250, 450, 350), ("servo_rotator", 250, 450, 350),
        ("servo_boom", 250, 450, 350), ("servo_claw", 250, 450, 335), ("servo_telescope", 250, 450, 340)]


def test_codec_is_cached_and_names_include_bit_fields():
    c = codec("input_slave", "tx")
    assert codec("input_slave", "tx") is c
    i = c.names.index("health")
    assert c.names[i:i + 11] == ("health", "enc1_ok", "enc2_ok", "enc3_ok", "tof_ok", "imu_ok", "zero_valid",
                                 "tof_fresh", "enc1_magnet", "enc2_magnet", "enc3_magnet")
    assert len(c.names) == 29


def test_decode_known_bytes():
    c = codec("input_slave", "tx")
    data = (struct.pack("<I8f", 7, 1.5, -2.0, 0.25, 123.0, 3.5, -4.5, 5.5, -6.0)
            + struct.pack("<H", 0b0011_1001_0100_0101) + struct.pack("<7H", 1, 2, 3, 4, 5, 6, 1234) + bytes([9, 2]))
    for rec in (c.decode(data), c.decode_fast(data), c.decode(data, c.compiled())):
        assert rec["sample_counter"] == 7 and rec["encoder2_rad"] == -2.0 and rec["gyro_rate_dps"] == -6.0
        assert rec["health"] == 0x3945
        assert (rec["enc1_ok"], rec["enc2_ok"], rec["enc3_ok"], rec["tof_ok"]) == (True, False, True, False)
        assert (rec["imu_ok"], rec["zero_valid"], rec["tof_fresh"]) == (False, False, True)
        assert (rec["enc1_magnet"], rec["enc2_magnet"], rec["enc3_magnet"]) == (1, 2, 3)
        assert rec["cycle_us"] == 1234 and rec["command_ack"] == 9 and rec["command_result"] == 2
        assert type(rec["enc1_ok"]) is bool and type(rec["enc1_magnet"]) is int and type(rec["tof_mm"]) is float


def test_encode_builds_word_from_sub_fields_and_zero_fills():
    c = codec("input_slave", "tx")
    values = {"enc1_ok": True, "imu_ok": True, "enc2_magnet": 3, "health": 0xFFFF, "cycle_us": 500}
    for data in (c.encode(values), c.encode_fast(values)):
        assert len(data) == 54
        assert struct.unpack_from("<H", data, 36)[0] == 0x0C11   # sub-fields win over the raw word
        assert struct.unpack_from("<H", data, 50)[0] == 500
        assert data[:36] == bytes(36)
    # raw word alone is kept as given
    assert struct.unpack_from("<H", c.encode_fast({"health": 0x8001}), 36)[0] == 0x8001
    assert c.encode({"health": 0x8001}) == c.encode_fast({"health": 0x8001})


def test_output_rx_encode_numbers():
    c = codec("output_slave", "rx")
    data = c.encode_fast({"heartbeat": 65535, "servo_slew": 350, "servo_telescope": 450})
    assert data == struct.pack("<7H", 65535, 350, 0, 0, 0, 0, 450)
    assert c.encode({"heartbeat": 65535, "servo_slew": 350, "servo_telescope": 450}) == data


def test_defaults_are_typed_zeros():
    d = codec("output_slave", "tx").defaults()
    assert d["heartbeat_echo"] == 0 and d["forced_neutral"] is False and d["status"] == 0
    assert codec("input_slave", "tx").defaults()["tilt_deg"] == 0.0


@pytest.mark.parametrize("path", ["decode", "decode_fast"])
def test_wrong_length_names_device_direction_expected_got(path):
    c = codec("input_slave", "tx")
    with pytest.raises(PdoLengthError, match=r"input_slave tx PDO: expected 54 bytes, got 53") as exc:
        getattr(c, path)(bytes(53))
    assert isinstance(exc.value, ValueError) and (exc.value.expected, exc.value.got) == (54, 53)


@pytest.mark.parametrize("path", ["encode", "encode_fast"])
@pytest.mark.parametrize("values, field", [({"servo_slew": 70000}, "servo_slew"), ({"heartbeat": -1}, "heartbeat"),
                                          ({"servo_jib": "x"}, "servo_jib")])
def test_bad_values_raise_value_error_naming_the_field(path, values, field):
    with pytest.raises(PdoValueError, match=field):
        getattr(codec("output_slave", "rx"), path)(values)


@pytest.mark.parametrize("path", ["encode", "encode_fast"])
@pytest.mark.parametrize("device, direction, values, field", [
    ("input_slave", "tx", {"encoder1_rad": math.nan}, "encoder1_rad"),
    ("input_slave", "tx", {"tof_mm": math.inf}, "tof_mm"),
    ("input_slave", "tx", {"tilt_deg": -math.inf}, "tilt_deg"),
    ("input_slave", "tx", {"gyro_rate_dps": 1e39}, "gyro_rate_dps"),      # beyond float32
    ("input_slave", "tx", {"encoder2_rad": "1.0"}, "encoder2_rad"),
    ("input_slave", "tx", {"encoder3_rad": None}, "encoder3_rad"),
    ("input_slave", "tx", {"enc1_ok": "yes"}, "enc1_ok"),
    ("input_slave", "tx", {"enc1_magnet": None}, "enc1_magnet"),
    ("input_slave", "tx", {"sample_counter": 1.5}, "sample_counter"),
    ("output_slave", "rx", {"servo_slew": math.nan}, "servo_slew"),
    ("output_slave", "rx", {"servo_boom": [1]}, "servo_boom"),
    ("output_slave", "rx", {"heartbeat": None}, "heartbeat"),
])
def test_every_bad_value_is_one_pdo_value_error(path, device, direction, values, field):
    with pytest.raises(PdoValueError) as info:
        getattr(codec(device, direction), path)(values)
    assert type(info.value) is PdoValueError
    assert f"{field}=" in str(info.value)


@pytest.mark.parametrize("path", ["encode", "encode_fast"])
def test_sub_field_too_wide_is_rejected(path):
    with pytest.raises(PdoValueError, match="enc1_magnet"):
        getattr(codec("input_slave", "tx"), path)({"enc1_magnet": 4})


@pytest.mark.parametrize("device, direction", PDOS)
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_fast_decode_equals_construct_decode(device, direction, data):
    c = codec(device, direction)
    raw = data.draw(st.binary(min_size=c.size, max_size=c.size))
    ref = c.decode(raw)
    assert _same(c.decode_fast(raw), ref)
    assert _same(c.decode(raw, c.compiled()), ref)


def _record_strategy(c):
    fields = {}
    for f in c.fields:
        t = f["type"]
        if t == "REAL":
            fields[f["name"]] = st.floats(width=32, allow_nan=False, allow_infinity=False)
        elif f.get("bits"):
            for b in f["bits"]:
                fields[b["name"]] = st.booleans() if b["width"] == 1 else st.integers(0, (1 << b["width"]) - 1)
        else:
            bits = f["size"] * 8
            signed = t in ("SINT", "INT", "DINT", "LINT")
            lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)
            fields[f["name"]] = st.integers(lo, hi)
    return st.fixed_dictionaries({}, optional=fields)


@pytest.mark.parametrize("device, direction", PDOS)
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_fast_encode_equals_construct_encode_and_round_trips(device, direction, data):
    c = codec(device, direction)
    rec = data.draw(_record_strategy(c))
    raw = c.encode(rec)
    assert c.encode_fast(rec) == raw
    assert c.encode(rec, c.compiled()) == raw
    back = c.decode_fast(raw)
    for k, v in rec.items():
        assert back[k] == v
    assert c.encode_fast(back) == raw


def test_unknown_device_or_direction_is_a_clear_key_error():
    with pytest.raises(KeyError, match="unknown device 'crane'"):
        codec("crane", "tx")
    with pytest.raises(KeyError, match="unknown device"):
        device_info("nope")
