"""esi/segment.yaml: the crane's bus as `cranecat gen` validates and generates it."""
from __future__ import annotations

import subprocess
import sys

import pytest

from cranecat import DEFAULT_SEGMENT_YAML, DEFAULT_YAML, REPO_ROOT
from cranecat.esi.segment_spec import REQUIRED_SIGNALS, load_bus
from cranecat.esi.sii import parse
from cranecat.esi.spec import load_segment
from cranecat.esi.yamlsrc import SpecError

TEXT = DEFAULT_SEGMENT_YAML.read_text()


@pytest.fixture(scope="module")
def ours():
    return load_segment(DEFAULT_YAML)


def _load(tmp_path, ours, text):
    path = tmp_path / "segment.yaml"
    path.write_text(text)
    return load_bus(path, ours)


def test_the_crane_bus_in_order_with_the_seed_identities(ours):
    bus = load_bus(DEFAULT_SEGMENT_YAML, ours)
    assert [p.key for p in bus.positions] == ["box_coupler", "box_analog", "output_slave", "input_slave"]
    ids = [(p.device.name, p.vendor_id, p.device.product_code, p.device.revision) for p in bus.positions]
    assert ids[0] == ("EK1818", 2, 0x071A2C52, 0x00120000)
    assert ids[1] == ("EL3255", 2, 0x0CB73052, 0x00170000)
    assert ids[2][1] == ids[3][1] == 0x0000079A
    assert bus.bench == ("output_slave", "input_slave")
    assert {s.name for s in bus.signals} == set(REQUIRED_SIGNALS)
    el = bus.position("box_analog").device
    assert el.pdo("tx").size == 20 and [p.index for p in el.all_pdos] == [0x1A00, 0x1A02, 0x1A04, 0x1A06, 0x1A08]
    assert bus.position("box_coupler").device.mailbox is None


def test_el3255_sii_announces_coe_and_maps_the_beckhoff_subindices():
    image = parse((REPO_ROOT / "esi/generated/EL3255.bin").read_bytes())
    assert image.mailbox_protocol & 0x04 and image.general.coe_details & 0x05 == 0x05
    assert image.standard_mailbox == (0x1000, 128, 0x1080, 128)
    assert [(s.start, s.length, s.type) for s in image.syncm[:2]] == [(0x1000, 128, 1), (0x1080, 128, 2)]
    entries = [(e.index, e.subindex, e.bit_len) for e in image.txpdo[1].entries]
    assert entries[0] == (0x6010, 0x01, 1) and entries[4] == (0x6010, 0x07, 1)
    assert entries[-1] == (0x6010, 0x11, 16) and sum(e[2] for e in entries) == 32


@pytest.mark.parametrize("old, new, message", [
    ("  - key: input_slave\n", "", "input_slave missing from the bus"),
    ("    device: EL3255\n", "    device: EL3256\n", "unknown third-party device 'EL3256'"),
    ("field: ch3_value,", "field: ch3_valu,", "'ch3_valu' is not a field of EL3255's inputs"),
    ("      lamp_red:           {field: ch10}\n", "", "not mapped to any position: lamp_red"),
    ("field: ch3}", "field: ch9}", "'ch9' is not a field of EK1818's inputs"),
    ("bench: [output_slave, input_slave]", "bench: [output_slave, output_slave]", "distinct devices"),
])
def test_bad_segment_files_are_refused_with_file_and_line(tmp_path, ours, old, new, message):
    assert old in TEXT
    with pytest.raises(SpecError) as info:
        _load(tmp_path, ours, TEXT.replace(old, new, 1))
    assert message in str(info.value) and str(info.value).startswith(str(tmp_path / "segment.yaml") + ":")


def test_gen_check_covers_the_segment_outputs(tmp_path):
    done = subprocess.run([sys.executable, "-m", "cranecat", "gen", "--check"], capture_output=True, text=True,
                          cwd=REPO_ROOT)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "all 8 generated files are up to date" in done.stdout
