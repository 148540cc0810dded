"""CLI behaviour that needs no network: help, refusals and user errors without tracebacks."""
from __future__ import annotations

import pytest

from cranecat.cli.main import main as cranecat

from .conftest import REFERENCE


@pytest.mark.parametrize("command", ["scan", "eeprom", "run", "demo"])
def test_every_command_has_help(command, capsys):
    with pytest.raises(SystemExit) as info:
        cranecat([command, "--help"])
    assert info.value.code == 0
    assert "usage: cranecat " + command in capsys.readouterr().out


def test_eeprom_write_refuses_foreign_identity_without_force(capsys):
    code = cranecat(["eeprom", "write", "--iface", "nonexistent0", "--slave", "2", str(REFERENCE / "INPUT_SLAVE.bin")])
    err = capsys.readouterr().err
    assert code == 1
    assert "refusing to write this image" in err
    assert "image product code 0xDEADBEEF, YAML expects 0x0CC00001" in err
    assert "Traceback" not in err


def test_eeprom_missing_file_is_a_user_error(tmp_path, capsys):
    code = cranecat(["eeprom", "verify", "--iface", "x", "--slave", "1", str(tmp_path / "none.bin")])
    assert code == 2
    assert "cannot read image" in capsys.readouterr().err


def test_scan_on_missing_interface_is_a_device_error(capsys):
    code = cranecat(["scan", "--iface", "nonexistent0"])
    err = capsys.readouterr().err
    assert code == 1 and "cannot open 'nonexistent0'" in err and "Traceback" not in err


def test_demo_without_namespace_rights_says_so_and_runs_the_simulation(monkeypatch, tmp_path, capsys):
    import cranecat.netns as netns

    monkeypatch.setattr(netns, "namespace_support", lambda: "not root: creating a network namespace needs root")
    code = cranecat(["demo", "--duration", "3", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0
    assert "cannot create a network namespace (not root" in out
    assert "running the in-process simulation" in out
    assert f"wrote {tmp_path / 'heave_cranecat.csv'}" in out
    assert (tmp_path / "heave_cranecat.csv").exists() and (tmp_path / "heave_cranecat_summary.json").exists()
    assert any(p.suffix == ".png" for p in tmp_path.iterdir())


def test_run_refuses_the_box_operator_on_the_bench(capsys):
    code = cranecat(["run", "--iface", "nonexistent0", "--segment", "bench", "--operator", "box"])
    err = capsys.readouterr().err
    assert code == 2 and "--operator box needs --segment crane" in err and "Traceback" not in err
