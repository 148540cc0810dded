"""`cranecat scan --map --json` on the emulated segment: every PDO entry of the YAML at the
offset the host codec (cranecat.pdo) reads it, SM / FMMU / ports / error counters from the
ESC; a re-ordered SII is reported one line per moved entry."""
from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import pytest

from cranecat.esi import sii
from cranecat.esi.spec import load_segment
from cranecat.pdo import codec, device_info

from .conftest import REPO

pytestmark = pytest.mark.usefixtures("needs_netns")


def _cli(emu, *args):
    cmd = [*emu.segment.exec_prefix(), sys.executable, "-m", "cranecat", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def _codec_entries(key: str, direction: str):
    """name -> (bit offset in the record, bit length, type) as the host codec decodes it."""
    out = {}
    for f in codec(key, direction).fields:
        if not f.get("bits"):
            out[f["name"]] = (8 * f["offset"], 8 * f["size"], f["type"])
        for b in f.get("bits", ()):
            out[b["name"]] = (8 * f["offset"] + b["shift"], b["width"], b["type"])
    return out


def test_scan_map_json_lists_every_yaml_entry_at_the_codec_offset(emulator):
    r = _cli(emulator, "scan", "--iface", emulator.iface, "--segment", "bench", "--map", "--json")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr
    result = json.loads(r.stdout)
    assert result["problems"] == [] and result["mapped"] is True
    assert [s["yaml"]["key"] for s in result["slaves"]] == ["output_slave", "input_slave"]
    image_bits = {"inputs": set(), "outputs": set()}
    for s in result["slaves"]:
        key, d = s["yaml"]["key"], s["detail"]
        assert d["state"] == "SAFEOP" and d["al_status_code"] == "0x0000"
        assert d["dc_supported"] is True
        assert d["ports"][0]["kind"] == "MII" and d["ports"][0]["link"] is True
        assert sum(d["errors"]["invalid_frame"] + d["errors"]["rx_error"]) == 0
        assert d["mailbox"] == "no mailbox"
        fmmu_start = {f["direction_name"]: 8 * f["logical_start"] + f["logical_start_bit"]
                      for f in d["fmmus"] if f["active"]}
        sms = {sm["type"]: sm for sm in d["sync_managers"]}
        info = device_info(key)
        assert sms["Outputs"]["start"] == 0x1000 and sms["Outputs"]["length"] == info["rx_size"]
        assert sms["Inputs"]["start"] == 0x1200 and sms["Inputs"]["length"] == info["tx_size"]
        mapped = {(e["direction"], e["name"]): e for e in d["entries"] if e["index"] != "0x0000"}
        for direction, master_view, fmmu_dir in (("rx", "outputs", "write"), ("tx", "inputs", "read")):
            want = _codec_entries(key, direction)
            got = {name: e for (dirn, name), e in mapped.items() if dirn == master_view}
            assert set(got) == set(want), (key, direction)
            for name, (bit, bit_len, dtype) in want.items():
                e = got[name]
                assert (e["record_bit"], e["bit_len"], e["type"]) == (bit, bit_len, dtype), (key, name)
                assert e["image_bit"] == fmmu_start[fmmu_dir] + bit, (key, name)
                assert e["record_offset"] == f"{bit // 8}.{bit % 8}"
                image_bits[master_view].add(e["image_bit"])
    # Both slaves' entries share one process image without overlapping.
    n = sum(len(_codec_entries(k, d)) for k in ("output_slave", "input_slave") for d in ("rx",))
    assert len(image_bits["outputs"]) == n


def test_scan_map_text_names_the_offsets(emulator):
    r = _cli(emulator, "scan", "--iface", emulator.iface, "--segment", "bench", "--map", "--sdo")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr
    out = r.stdout
    # Process image: outputs 0..15 (14 B + 2 B), the input slave's inputs after the output slave's 20 B.
    assert "outputs   14.0  0x7000:01  command                  USINT   8" in out
    assert "inputs    36.0  0x6000:01  sample_counter           UDINT  32" in out
    assert "inputs    72.6  0x6000:10  tof_fresh                BOOL    1" in out
    assert "FMMU1     logical 0x00000024.0  length  54  physical 0x1200  read  Inputs" in out
    assert out.count("mailbox   no mailbox") == 2
    assert "segment matches esi/slaves.yaml" in out


def test_reordered_sii_is_one_line_per_moved_entry(make_emulator, tmp_path):
    segment = load_segment(REPO / "esi" / "slaves.yaml")
    device = segment.device("input_slave")
    tx = device.pdos["tx"]
    e = list(tx.entries)
    e[1], e[2] = e[2], e[1]                                        # encoder1_rad <-> encoder2_rad
    changed = dataclasses.replace(device, pdos={**device.pdos, "tx": dataclasses.replace(tx, entries=tuple(e))})
    image = tmp_path / "swapped.bin"
    image.write_bytes(sii.encode(segment, changed))
    emu = make_emulator("--sii-input", str(image))
    r = _cli(emu, "scan", "--iface", emu.iface, "--segment", "bench", "--map")
    assert r.returncode == 3, r.stdout[-3000:] + r.stderr      # a mismatch is a bus fault
    lines = [ln.strip() for ln in r.stdout.split("MISMATCH against esi/slaves.yaml:")[1].splitlines() if ln.strip()]
    assert lines == [
        "- slave 2 (CRANECAT_INPUT): inputs entry 'encoder1_rad' sits at 8.0, the host codec reads it at 4.0",
        "- slave 2 (CRANECAT_INPUT): inputs entry 'encoder2_rad' sits at 4.0, the host codec reads it at 8.0",
    ]


def test_plain_scan_json_has_identities_states_and_the_verdict(emulator):
    r = _cli(emulator, "scan", "--iface", emulator.iface, "--segment", "bench", "--no-map", "--json")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr
    result = json.loads(r.stdout)
    assert result["mapped"] is False and result["matches"] is True
    assert [(s["name"], s["product_code"], s["input_bytes"]) for s in result["slaves"]] == [
        ("CRANECAT_OUTPUT", "0x0CC00002", None), ("CRANECAT_INPUT", "0x0CC00001", None)]
    assert all(s["state"] in ("INIT", "PREOP") and s["sii"].startswith("EEPROM 32 kbit") for s in result["slaves"])
    assert all("detail" not in s for s in result["slaves"])


def test_eeprom_decode_and_dump_read_a_live_slave_through_its_end_marker(emulator):
    image = (REPO / "esi" / "generated" / "CRANECAT_INPUT.bin").read_bytes()
    r = _cli(emulator, "eeprom", "decode", "--iface", emulator.iface, "--slave", "2", "--json")
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr
    live = json.loads(r.stdout)
    from cranecat.esi.sii_report import report

    want = report(image)
    assert live["source"] == f"slave 2 (CRANECAT_INPUT) on {emulator.iface}"
    assert {k: live[k] for k in want if k != "bytes"} == {k: v for k, v in want.items() if k != "bytes"}
    end = 2 * want["end_word"] + 2
    assert live["bytes"] == end                          # read up to and including the end marker
    r = _cli(emulator, "eeprom", "dump", "--iface", emulator.iface, "--slave", "2")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == f"slave 2 (CRANECAT_INPUT) on {emulator.iface}: {end} bytes"
    assert lines[1].startswith("0x0000: 0380 6E00 00FF 00FF 0000 0000 0000 0022")


def test_crane_bus_scan_lists_the_el3255_object_dictionary(make_emulator):
    emu = make_emulator("--segment", "crane")
    r = _cli(emu, "scan", "--iface", emu.iface, "--map", "--sdo", "--json")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr
    result = json.loads(r.stdout)
    details = {s["name"]: s["detail"] for s in result["slaves"]}
    assert list(details) == ["EK1818", "EL3255", "CRANECAT_OUTPUT", "CRANECAT_INPUT"]
    el = details["EL3255"]
    assert el["has_coe"] and el["mailbox"].startswith("CoE out 0x1000+128")
    objects = {o["index"]: o for o in el["od"]}
    assert {0x1000, 0x1018} <= set(objects)
    assert [s["name"] for s in objects[0x1018]["subentries"][1:5]] == ["Vendor ID", "Product code", "Revision",
                                                                       "Serial number"]
    assert all(details[k]["od"] is None and details[k]["mailbox"] == "no mailbox"
               for k in ("EK1818", "CRANECAT_OUTPUT", "CRANECAT_INPUT"))
    # our slaves' entries still sit where the host codec reads them, after the box's bytes
    assert result["problems"] == [] and result["source"] == "esi/segment.yaml"
