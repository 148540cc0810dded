"""Identity and size checks name the slave, the expected and the found value."""
import pytest

from cranecat.ethercat.errors import SegmentMismatchError
from cranecat.ethercat.segment import (ExpectedSlave, FoundSlave, check_identities, check_sizes,
                                       expected_segment)

OUT = ExpectedSlave("output_slave", "CRANECAT_OUTPUT", 0x79A, 0x0CC00002, 0x10000, 20, 14, 0)
INP = ExpectedSlave("input_slave", "CRANECAT_INPUT", 0x79A, 0x0CC00001, 0x10000, 54, 2, 1)


def found(exp, **changes):
    values = dict(position=exp.position, name=exp.name, vendor_id=exp.vendor_id,
                  product_code=exp.product_code, revision=exp.revision,
                  input_bytes=exp.input_bytes, output_bytes=exp.output_bytes)
    values.update(changes)
    return FoundSlave(**values)


def test_matching_segment_passes():
    check_identities([OUT, INP], [found(OUT), found(INP)])
    check_sizes([OUT, INP], [found(OUT), found(INP)])


def test_product_code_mismatch_names_slave_expected_and_found():
    with pytest.raises(SegmentMismatchError) as info:
        check_identities([OUT, INP], [found(OUT), found(INP, product_code=0xDEADBEEF, name="INPUT_SLAVE")])
    text = str(info.value)
    assert "slave 2 (CRANECAT_INPUT)" in text
    assert "expected 0x0CC00001" in text and "found 0xDEADBEEF" in text
    assert len(info.value.problems) == 1


def test_missing_slave_is_a_count_problem():
    with pytest.raises(SegmentMismatchError) as info:
        check_identities([OUT, INP], [found(OUT)])
    assert "slave count: expected 2" in str(info.value) and "found 1" in str(info.value)


def test_size_mismatch_names_direction_and_bytes():
    with pytest.raises(SegmentMismatchError) as info:
        check_sizes([OUT, INP], [found(OUT, output_bytes=12), found(INP)])
    text = str(info.value)
    assert "slave 1 (CRANECAT_OUTPUT): mapped outputs (RxPDO) expected 14 bytes, found 12" in text


def test_expected_segment_follows_yaml():
    segment = expected_segment()
    assert [s.key for s in segment] == ["output_slave", "input_slave"]
    assert [s.name for s in segment] == ["CRANECAT_OUTPUT", "CRANECAT_INPUT"]
    assert segment[0].product_code == 0x0CC00002 and segment[1].product_code == 0x0CC00001
    assert segment[1].input_bytes == 54
    assert segment[0].output_bytes == 14 and segment[0].input_bytes == 20


def _crane_found(order):
    expected = expected_segment("crane")
    by_key = {e.key: e for e in expected}
    return expected, [found(by_key[key], position=n) for n, key in enumerate(order)]


def test_crane_segment_from_segment_yaml():
    segment = expected_segment("crane")
    assert [s.key for s in segment] == ["box_coupler", "box_analog", "output_slave", "input_slave"]
    assert [(s.input_bytes, s.output_bytes) for s in segment] == [(1, 1), (20, 0), (20, 14), (54, 2)]
    assert segment[1].vendor_id == 2 and segment[1].product_code == 0x0CB73052


def test_the_box_at_another_position_names_where_each_device_is():
    expected, got = _crane_found(["output_slave", "input_slave", "box_coupler", "box_analog"])
    with pytest.raises(SegmentMismatchError) as info:
        check_identities(expected, got)
    lines = info.value.problems
    assert len(lines) == 4                       # one per misplaced device, no count line
    assert lines[0].startswith("slave 1 (EK1818): expected box_coupler here (EK1818 vendor 0x00000002 "
                               "product 0x071A2C52 revision 0x00120000), found it at slave 3")
    assert lines[3].endswith("found it at slave 2") and "slave 4 (CRANECAT_INPUT)" in lines[3]
    assert "esi/segment.yaml" in str(info.value) and "--segment bench" not in str(info.value)


def test_a_wrong_terminal_in_the_box_names_expected_and_found():
    expected, got = _crane_found(["box_coupler", "box_analog", "output_slave", "input_slave"])
    got[1] = FoundSlave(1, "EL3102", 2, 0x0C1E3052, 0x00100000)
    with pytest.raises(SegmentMismatchError) as info:
        check_identities(expected, got)
    assert info.value.problems == [
        "slave 2 (EL3255): product code expected 0x0CB73052, found 0x0C1E3052 (name in SII: 'EL3102')",
        "slave 2 (EL3255): revision expected 0x00170000, found 0x00100000"]
