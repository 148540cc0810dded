"""End to end: the real SOEM master (pysoem) against the emulated four-slave crane segment
(Beckhoff control box with the EL3255's CoE mailbox, then our two slaves)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
VENDOR_BECKHOFF, VENDOR_ABT = 2, 0x0000079A


@pytest.fixture(scope="module")
def box_run(tmp_path_factory):
    from cranecat.sandbox.emulator import running_emulator
    from cranecat.netns import namespace_support, veth_segment
    reason = namespace_support()
    if reason:
        pytest.skip(f"needs a network namespace: {reason}")
    workdir = tmp_path_factory.mktemp("box")
    with veth_segment() as segment, running_emulator(segment, ["--segment", "crane"], workdir=str(workdir)) as emu:
        done = subprocess.run([*segment.exec_prefix(), sys.executable, str(HERE / "box_probe.py"),
                               segment.master_iface, emu.control_path], capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr + emu.stderr_tail()
        result = json.loads(done.stdout.strip().splitlines()[-1])
        result["emu_stderr"] = emu.stderr_tail(50)
        return result


def test_four_slaves_with_the_seed_identities(box_run):
    assert box_run["found"] == 4
    assert box_run["slaves"] == [["EK1818", VENDOR_BECKHOFF, 0x071A2C52, 0x00120000],
                                 ["EL3255", VENDOR_BECKHOFF, 0x0CB73052, 0x00170000],
                                 ["CRANECAT_OUTPUT", VENDOR_ABT, 0x0CC00002, 0x00010000],
                                 ["CRANECAT_INPUT", VENDOR_ABT, 0x0CC00001, 0x00010000]]


def test_config_map_read_the_el3255_pdo_assignment_over_coe(box_run):
    assert "sdo_uploads=0 " in box_run["sdo_before_map"]
    after = box_run["sdo_after_map"]
    uploads = int(after.split("sdo_uploads=")[1].split()[0])
    # 0x1C00:0,3,4, 0x1C12:0, 0x1C13:0..5, and 0x1A0x:0..10 for five PDOs
    assert uploads >= 3 + 1 + 6 + 5 * 11
    assert "0x1A00,0x1A02,0x1A04,0x1A06,0x1A08,0x1C00,0x1C12,0x1C13" in after
    assert box_run["sizes"] == [[1, 1], [0, 20], [14, 20], [2, 54]]
    assert box_run["iomap"] == 1 + 1 + 20 + 14 + 20 + 2 + 54
    assert box_run["assign"] == [0x1A00, 0x1A02, 0x1A04, 0x1A06, 0x1A08]


def test_sdo_read_of_the_identity_and_abort_codes(box_run):
    assert box_run["identity"] == [VENDOR_BECKHOFF, 0x0CB73052, 0x00170000, 0]
    assert box_run["name"] == "EL3255"
    assert box_run["abort_no_object"] == 0x06020000
    assert box_run["abort_no_subindex"] == 0x06090011
    assert box_run["abort_read_only"] == 0x06010002
    assert box_run["limit_readback"] == 16000


def test_the_object_dictionary_lists_over_sdo_information(box_run):
    indices = box_run["od_indices"]
    for index in (0x1000, 0x1008, 0x1009, 0x100A, 0x1018, 0x1C00, 0x1C12, 0x1C13, 0x1A00, 0x1A08, 0x6000, 0x6040, 0x8000):
        assert index in indices
    assert box_run["od_value_entry"] == ["ch1_value", 0x0003, 16]          # 0x6000:11 INT


def test_the_segment_reaches_op_and_the_box_data_arrives(box_run):
    assert box_run["op"] == 8 and box_run["states"] == [8, 8, 8, 8]
    # LRW: EK1818 3, EL3255 1 (inputs only), output slave 3, input slave 3
    assert box_run["expected_wkc"] == 10 and box_run["wkcs"] == [10] * 50
    status, value = box_run["el3255_ch1"]
    assert value == 20000 and not status & 0x0043
    assert (status >> 4) & 0x03 == 0 and (status >> 2) & 0x03 == 2        # limit 1 enabled: above 16000
    assert box_run["ek1818_inputs"] == 0b100                               # ch3: Auto selector
    status, _ = box_run["el3255_ch1_error"]
    assert status & 0x0040 and status & 0x4000                             # error, TxPDO state invalid
    assert "lamp_red=1" in box_run["box_status"] and "lamp_green=0" in box_run["box_status"]
    assert "box lamps lamp_green=0 lamp_red=1" in box_run["emu_stderr"]


def test_scan_compares_the_found_bus_with_segment_yaml(make_emulator):
    for segment_kind, code, text in (("crane", 0, "segment matches esi/segment.yaml"),
                                      ("bench", 3, "use --segment bench to run without it")):
        emu = make_emulator("--segment", segment_kind)
        done = subprocess.run([*emu.segment.exec_prefix(), sys.executable, "-m", "cranecat", "scan", "--iface",
                               emu.iface, "--no-sii"], capture_output=True, text=True, timeout=120)
        assert done.returncode == code, done.stdout + done.stderr
        assert text in done.stdout
        if code:
            assert "slave 1 (EK1818): box_coupler not on the bus" in done.stdout
