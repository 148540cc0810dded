"""ESI XML: XSD validity, equivalence with the seed's reference files, determinism."""
from __future__ import annotations


import pytest
from lxml import etree

from cranecat.esi import esixml

from .conftest import REFERENCE


@pytest.fixture(scope="module")
def schema():
    return etree.XMLSchema(etree.parse(str(REFERENCE / "EtherCATInfo.xsd")))


def _num(text: str) -> int:
    """ESI HexDecValue: '#x1A00' or decimal."""
    text = text.strip()
    return int(text[2:], 16) if text.startswith("#x") else int(text)


def _summary(root) -> list[dict]:
    """What a master needs from each device, independent of formatting and comments."""
    devices = []
    for dev in root.iter("Device"):
        t = dev.find("Type")
        pdos = []
        for p in dev:
            if p.tag not in ("RxPdo", "TxPdo"):
                continue
            pdos.append({
                "dir": p.tag, "index": _num(p.findtext("Index")), "sm": int(p.get("Sm")),
                "name": p.findtext("Name"), "fixed": p.get("Fixed") in ("1", "true"),
                "mandatory": p.get("Mandatory") in ("1", "true"),
                "entries": [(_num(e.findtext("Index")), _num(e.findtext("SubIndex") or "0"),
                             int(e.findtext("BitLen")), e.findtext("Name"), e.findtext("DataType"))
                            for e in p.findall("Entry")],
            })
        devices.append({
            "type": t.text, "product": _num(t.get("ProductCode")), "revision": _num(t.get("RevisionNo")),
            "name": dev.findtext("Name"), "physics": dev.get("Physics"), "group": dev.findtext("GroupType"),
            "fmmu": [f.text for f in dev.findall("Fmmu")],
            "sm": [(s.text, _num(s.get("StartAddress")), _num(s.get("ControlByte")), _num(s.get("Enable")))
                   for s in dev.findall("Sm")],
            "pdos": pdos,
            "dc": [(o.findtext("Name"), o.findtext("Desc"), _num(o.findtext("AssignActivate")),
                    o.findtext("CycleTimeSync0"), (o.find("CycleTimeSync0").get("Factor") if o.find("CycleTimeSync0") is not None else None),
                    o.findtext("ShiftTimeSync0")) for o in dev.iter("OpMode")],
            "bytesize": int(dev.findtext("Eeprom/ByteSize")),
            "config": dev.findtext("Eeprom/ConfigData").strip().upper(),
        })
    vendor = (_num(root.findtext("Vendor/Id")), root.findtext("Vendor/Name").strip())
    return [dict(d, vendor=vendor) for d in devices]


def test_reference_files_validate(schema):
    for name in ("INPUT_SLAVE", "OUTPUT_SLAVE"):
        assert schema.validate(etree.parse(str(REFERENCE / f"{name}.xml"))), schema.error_log


def test_cranecat_esi_is_valid_and_holds_both_devices(schema, segment):
    (name, data), = esixml.render_files(segment, "esi/slaves.yaml")
    assert name == "cranecat.xml"
    root = etree.fromstring(data)
    assert schema.validate(root), schema.error_log
    devs = _summary(root)
    assert [(d["type"], d["product"], d["revision"]) for d in devs] == [
        ("CRANECAT_OUTPUT", 0x0CC00002, 0x00010000), ("CRANECAT_INPUT", 0x0CC00001, 0x00010000)]
    out, inp = devs
    assert out["sm"] == [("Outputs", 0x1000, 0x64, 1), ("Inputs", 0x1200, 0x20, 1)]
    assert out["fmmu"] == ["Outputs", "Inputs"]
    assert [(p["dir"], p["index"], p["sm"]) for p in out["pdos"]] == [("RxPdo", 0x1600, 0), ("TxPdo", 0x1A00, 1)]
    assert sum(e[2] for e in out["pdos"][1]["entries"]) == 20 * 8
    assert sum(e[2] for e in inp["pdos"][1]["entries"]) == 54 * 8
    assert inp["pdos"][0]["entries"] == [(0x7000, 1, 8, "command", "USINT"), (0x7000, 2, 8, "command_seq", "USINT")]
    # bit fields of `health`: named BOOL/BIT2 entries, unused bits as Index-0 gaps
    health = [e for e in inp["pdos"][1]["entries"] if e[0] == 0 or e[4] in ("BOOL", "BIT2")]
    assert health == [
        (0x6000, 10, 1, "enc1_ok", "BOOL"), (0x6000, 11, 1, "enc2_ok", "BOOL"), (0x6000, 12, 1, "enc3_ok", "BOOL"),
        (0x6000, 13, 1, "tof_ok", "BOOL"), (0x6000, 14, 1, "imu_ok", "BOOL"), (0x6000, 15, 1, "zero_valid", "BOOL"),
        (0x6000, 16, 1, "tof_fresh", "BOOL"), (0, 0, 1, None, None), (0x6000, 17, 2, "enc1_magnet", "BIT2"),
        (0x6000, 18, 2, "enc2_magnet", "BIT2"), (0x6000, 19, 2, "enc3_magnet", "BIT2"), (0, 0, 2, None, None)]
    assert {d["config"] for d in devs} == {"8003006EFF00FF000000"} and {d["bytesize"] for d in devs} == {4096}


@pytest.mark.parametrize("name", ["INPUT_SLAVE", "OUTPUT_SLAVE"])
def test_legacy_esi_is_equivalent_to_reference(schema, legacy, name):
    files = dict(esixml.render_files(legacy, "esi/profiles/uiademocrane.yaml"))
    assert sorted(files) == ["INPUT_SLAVE.xml", "OUTPUT_SLAVE.xml"]
    ours = etree.fromstring(files[f"{name}.xml"])
    assert schema.validate(ours), schema.error_log
    theirs = etree.parse(str(REFERENCE / f"{name}.xml")).getroot()
    ref = _summary(theirs)
    got = _summary(ours)
    # the reference group is SSC_Device/EasyCAT too; compare everything the master uses
    assert got == ref


def test_xml_is_deterministic(segment, legacy):
    assert esixml.render_files(segment, "x") == esixml.render_files(segment, "x")
    assert esixml.render_files(legacy, "x") == esixml.render_files(legacy, "x")
    assert b"GENERATED" in esixml.render_files(segment, "x")[0][1]
