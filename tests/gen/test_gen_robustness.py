"""`cranecat gen` on hostile input: one line naming file:line, exit 2, nothing written; and
outputs written all or none."""
from __future__ import annotations

import os
import re
import threading
from pathlib import Path

import pytest

from cranecat.cli.main import main

REPO = Path(__file__).resolve().parents[2]
SLAVES = (REPO / "esi" / "slaves.yaml").read_text()
LONG = "A" * 300


def _line_of(text: str, needle: str) -> int:
    return text.count("\n", 0, text.index(needle)) + 1


# (id, yaml text, line needle, message regex)
CASES = [
    ("device_name_over_255_bytes", SLAVES.replace("name: CRANECAT_OUTPUT", f"name: {LONG}", 1),
     f"name: {LONG}", r"300 bytes; a name may have at most 255"),
    ("entry_name_over_255_bytes", SLAVES.replace("name: heartbeat, type", f"name: h{'a' * 300}, type", 1),
     "name: haaaa", r"301 bytes; a name may have at most 255"),
    ("eeprom_too_small_for_image", SLAVES.replace("eeprom_bytes: 4096", "eeprom_bytes: 256", 1),
     "eeprom_bytes: 256", r"SII needs \d+ bytes, EEPROM holds 256"),
    ("nul_in_description", SLAVES.replace('description: "cranecat output slave', 'description: "cranecat\\0 slave', 1),
     'description: "cranecat\\0', r"control character '\\x00'"),
    ("control_char_in_unit", SLAVES.replace("unit: rad,", 'unit: "r\\x07d",', 1), 'unit: "r\\x07d"',
     r"control character '\\x07'"),
    ("nesting_5000_deep", "segment: " + "[" * 5000 + "]" * 5000 + "\n", None, r"nested deeper than 64 levels"),
    ("sm_overlap", SLAVES.replace("start: 0x1200, control: 0x20", "start: 0x1008, control: 0x20", 1),
     "start: 0x1008", r"overlaps sync manager 0 \(0x1000\.\.0x1029"),
    ("sm_past_ffff", SLAVES.replace("start: 0x1200, control: 0x20", "start: 0xFFF8, control: 0x20", 1),
     "start: 0xFFF8", r"runs past 0xFFFF"),
    ("sm_in_register_area", SLAVES.replace("start: 0x1000, control: 0x64", "start: 0x0800, control: 0x64", 1),
     "start: 0x0800", r"register area"),
    ("too_many_fmmus", SLAVES.replace("    sync_managers:\n", "    fmmu: [Outputs, Inputs, Outputs, Inputs, Outputs]\n"
                                      "    sync_managers:\n", 1), "fmmu: [", r"5 FMMUs; SOEM configures at most 4"),
    ("fmmu_missing_for_sm", SLAVES.replace("    sync_managers:\n", "    fmmu: [Outputs]\n    sync_managers:\n", 1),
     "fmmu: [", r"0 Inputs FMMU\(s\) for 1 inputs sync manager"),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_hostile_yaml_is_one_line_with_file_line(case, tmp_path, capsys):
    _id, text, needle, pattern = case
    src = tmp_path / "bad.yaml"
    src.write_text(text)
    out = tmp_path / "out"
    rc = main(["gen", "--yaml", str(src), "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert re.search(pattern, err), err
    m = re.search(re.escape(str(src)) + r":(\d+): ", err)
    assert m, f"no file:line in {err!r}"
    if needle is not None:
        assert int(m.group(1)) == _line_of(text, needle), err
    assert not out.exists()


def test_fifo_as_yaml_is_refused_without_blocking(tmp_path, capsys):
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    result = []
    worker = threading.Thread(target=lambda: result.append(main(["gen", "--yaml", str(fifo), "--out", str(tmp_path / "o")])),
                              daemon=True)
    worker.start()
    worker.join(10)
    if worker.is_alive():      # unblock the reader so the test process can end
        with open(fifo, "w"):
            pass
        pytest.fail("gen blocked reading a FIFO")
    err = capsys.readouterr().err
    assert result == [2] and re.search("not a (regular )?file", err) and err.count("\n") == 1


def test_directory_as_yaml_is_refused(tmp_path, capsys):
    assert main(["gen", "--yaml", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert re.search("not a (regular )?file", capsys.readouterr().err)


def test_one_output_that_is_a_directory_means_nothing_is_written(tmp_path, capsys):
    out = tmp_path / "out"
    (out / "CRANECAT_INPUT.bin").mkdir(parents=True)      # an output path taken by a directory
    rc = main(["gen", "--yaml", str(REPO / "esi" / "slaves.yaml"), "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 1 and "CRANECAT_INPUT.bin is a directory; nothing was written" in err
    assert sorted(p.name for p in out.iterdir()) == ["CRANECAT_INPUT.bin"]      # no file, no temporary


def test_outputs_replace_old_files_only_when_all_are_written(tmp_path, capsys, monkeypatch):
    from cranecat.esi import generate

    out = tmp_path / "out"
    assert main(["gen", "--yaml", str(REPO / "esi" / "slaves.yaml"), "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    for p in out.iterdir():
        p.write_bytes(b"old")
    real_fdopen = os.fdopen
    calls = []

    def full_disk_on_third(fd, mode="r", *a, **k):
        calls.append(fd)
        if len(calls) == 3:
            os.close(fd)
            raise OSError(28, "No space left on device", "third-output")
        return real_fdopen(fd, mode, *a, **k)

    monkeypatch.setattr(generate.os, "fdopen", full_disk_on_third)
    rc = main(["gen", "--yaml", str(REPO / "esi" / "slaves.yaml"), "--out", str(out)])
    assert rc == 1 and "No space left on device; nothing was written" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == {name: b"old" for name in before}
