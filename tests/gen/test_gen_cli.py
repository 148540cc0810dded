"""`cranecat gen`: outputs, unchanged files, --check, determinism, the legacy profile."""
from __future__ import annotations

import os
import runpy
import shutil
import subprocess
from pathlib import Path

import pytest

from cranecat.cli.main import main
from cranecat.esi import generate
from cranecat.esi.spec import load_segment

REPO = Path(__file__).resolve().parents[2]
SLAVES = REPO / "esi" / "slaves.yaml"
LEGACY = REPO / "esi" / "profiles" / "uiademocrane.yaml"
OUTPUT_NAMES = ["CRANECAT_INPUT.bin", "CRANECAT_OUTPUT.bin", "cranecat.xml", "cranecat_pdo.h", "generated_layout.py"]


def test_committed_outputs_are_current():
    """The tree's generated files equal a fresh render of esi/slaves.yaml (CI's --check)."""
    outputs = generate.plan(load_segment(SLAVES), SLAVES)
    assert sorted(str(o.path.relative_to(REPO)) for o in outputs) == sorted([
        "esi/generated/cranecat.xml", "esi/generated/CRANECAT_OUTPUT.bin", "esi/generated/CRANECAT_INPUT.bin",
        "firmware/lib/pdo/cranecat_pdo.h", "host/cranecat/pdo/generated_layout.py"])
    stale = [str(o.path) for o in outputs if not generate.is_current(o)]
    assert not stale, f"run `cranecat gen`: {stale}"


def test_default_check_reads_slaves_yaml_and_default_places(capsys):
    assert main(["gen", "--check"]) == 0
    assert "all 8 generated files are up to date" in capsys.readouterr().out     # + esi/segment.yaml: 2 SII, 1 layout


def test_out_writes_flat_then_reports_unchanged_without_touching(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["gen", "--yaml", str(SLAVES), "--out", str(out)]) == 0
    first = capsys.readouterr().out
    assert sorted(os.listdir(out)) == OUTPUT_NAMES
    assert first.count("wrote") == 5
    mtimes = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    os.utime(out / "cranecat.xml", ns=(1, 1))            # make any rewrite visible
    assert main(["gen", "--yaml", str(SLAVES), "--out", str(out)]) == 0
    second = capsys.readouterr().out
    assert second.count("unchanged") == 5 and "wrote" not in second
    assert (out / "cranecat.xml").stat().st_mtime_ns == 1
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.name != "cranecat.xml"} == \
        {k: v for k, v in mtimes.items() if k != "cranecat.xml"}


def test_check_names_every_stale_file_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["gen", "--yaml", str(SLAVES), "--out", str(out), "--check"]) == 1
    text = capsys.readouterr().out
    assert all(f"stale: {out / n}" in text for n in OUTPUT_NAMES) and not out.exists()
    assert main(["gen", "--yaml", str(SLAVES), "--out", str(out)]) == 0
    assert main(["gen", "--yaml", str(SLAVES), "--out", str(out), "--check"]) == 0
    capsys.readouterr()
    (out / "cranecat_pdo.h").write_text("/* hand edit */\n")
    (out / "CRANECAT_INPUT.bin").unlink()
    assert main(["gen", "--yaml", str(SLAVES), "--out", str(out), "--check"]) == 1
    text = capsys.readouterr().out
    assert "stale:" in text and text.count("stale:") == 2
    assert "cranecat_pdo.h" in text and "CRANECAT_INPUT.bin" in text
    assert (out / "cranecat_pdo.h").read_text() == "/* hand edit */\n" and not (out / "CRANECAT_INPUT.bin").exists()


def test_outputs_are_byte_stable(tmp_path):
    for src in (SLAVES, LEGACY):
        a, b = tmp_path / f"{src.stem}_a", tmp_path / f"{src.stem}_b"
        assert main(["gen", "--yaml", str(src), "--out", str(a)]) == 0
        assert main(["gen", "--yaml", str(src), "--out", str(b)]) == 0
        assert sorted(os.listdir(a)) == sorted(os.listdir(b))
        for name in os.listdir(a):
            assert (a / name).read_bytes() == (b / name).read_bytes(), name
            assert not name.endswith(".tmp")


def test_legacy_profile_through_the_cli_matches_reference_images(tmp_path):
    out = tmp_path / "legacy"
    assert main(["gen", "--yaml", str(LEGACY), "--out", str(out)]) == 0
    assert sorted(os.listdir(out)) == ["INPUT_SLAVE.bin", "INPUT_SLAVE.xml", "OUTPUT_SLAVE.bin", "OUTPUT_SLAVE.xml",
                                       "cranecat_pdo.h", "generated_layout.py"]
    for name in ("INPUT_SLAVE.bin", "OUTPUT_SLAVE.bin"):
        assert (out / name).read_bytes() == (REPO / "tests" / "reference" / name).read_bytes()
    # the legacy layout also works with the codec (camelCase names kept)
    from cranecat.pdo import codecs_for_layout
    ns = runpy.run_path(str(out / "generated_layout.py"))
    codecs = codecs_for_layout(type("L", (), ns))
    c = codecs[("input_slave", "tx")]
    assert c.size == 25 and c.names[0] == "encoder1Rad" and c.names[-1] == "mpuCalibrated"
    assert codecs[("output_slave", "rx")].size == 12
    # camelCase struct members compile too
    if shutil.which("g++"):
        src = tmp_path / "legacy.cpp"
        src.write_text('#include "cranecat_pdo.h"\nfloat f(const cc_input_slave_tx_t *t) { return t->encoder1Rad; }\n'
                       "static_assert(CC_INPUT_SLAVE_TX_OFFSET_MPUCALIBRATED == 24, \"seed offset\");\n")
        subprocess.run(["g++", "-std=gnu++11", "-Wall", "-Werror", f"-I{out}", "-c", str(src), "-o",
                        str(tmp_path / "legacy.o")], check=True)


def test_generated_layout_module_is_pure_data_equal_to_the_package_one():
    ns = runpy.run_path(str(REPO / "host" / "cranecat" / "pdo" / "generated_layout.py"))
    from cranecat.pdo import generated_layout
    assert ns["DEVICES"] == generated_layout.DEVICES and ns["BUS_ORDER"] == ("output_slave", "input_slave")
    text = (REPO / "host" / "cranecat" / "pdo" / "generated_layout.py").read_text()
    assert "import" not in text


def test_help_explains(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["gen", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "--check" in text and "--out DIR" in text and "esi/slaves.yaml" in text
