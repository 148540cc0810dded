"""`--firmware simavr` refuses to start with one line that names the fix: the Debian packages
when simavr is not installed, the build command when the library or an image is missing
or stale (cranecat.emu.firmware_simavr)."""
from __future__ import annotations

import json

import pytest

from cranecat.emu import firmware_simavr
from cranecat.errors import EXIT_IO

BUILD_COMMAND = "tools/env.sh python -m cranecat.emu.firmware_simavr"


@pytest.fixture
def built(monkeypatch, tmp_path):
    """A pretend complete back end in tmp_path: library, both images, a current stamp."""
    lib = tmp_path / "libcc_simavr.so"
    lib.write_bytes(b"")
    pio = tmp_path / "pio"
    for env in ("input_slave", "output_slave"):
        (pio / env).mkdir(parents=True)
        (pio / env / "program.elf").write_bytes(b"")
    stamp = pio / "stamp.json"
    stamp.write_text(json.dumps({"input_slave": "d", "output_slave": "d"}))
    monkeypatch.setattr(firmware_simavr, "LIBRARY", lib)
    monkeypatch.setattr(firmware_simavr, "PIO_DIR", pio)
    monkeypatch.setattr(firmware_simavr, "STAMP", stamp)
    monkeypatch.setattr(firmware_simavr, "sources_digest", lambda: "d")
    monkeypatch.setattr(firmware_simavr, "library_status", lambda: None)
    monkeypatch.setattr(firmware_simavr, "check_simavr", lambda: None)
    monkeypatch.setattr(firmware_simavr, "REPO_ROOT", tmp_path)
    return tmp_path


def test_complete_back_end_passes_the_check(built):
    firmware_simavr.check("complementary")


def test_simavr_not_installed_names_the_debian_packages(monkeypatch):
    monkeypatch.setattr(firmware_simavr.ctypes.util, "find_library", lambda name: None)
    with pytest.raises(firmware_simavr.SimavrMissing) as exc:
        firmware_simavr.check_simavr()
    assert "apt-get install simavr libsimavr-dev libelf-dev" in str(exc.value)
    assert exc.value.exit_code == EXIT_IO


def test_missing_image_names_the_build_command(built):
    (built / "pio" / "output_slave" / "program.elf").unlink()
    with pytest.raises(firmware_simavr.FirmwareBuildError, match="output_slave/program.elf missing") as exc:
        firmware_simavr.check("complementary")
    assert f"run `{BUILD_COMMAND}`" in str(exc.value)


def test_image_from_other_sources_is_stale(built, monkeypatch):
    monkeypatch.setattr(firmware_simavr, "sources_digest", lambda: "changed")
    with pytest.raises(firmware_simavr.FirmwareBuildError, match="stale") as exc:
        firmware_simavr.check("complementary")
    assert f"run `{BUILD_COMMAND}`" in str(exc.value)


def test_seed_build_names_its_variant_in_the_command(built):
    with pytest.raises(firmware_simavr.FirmwareBuildError, match="input_slave_ma32") as exc:
        firmware_simavr.check("ma32")
    assert f"run `{BUILD_COMMAND} --variant ma32`" in str(exc.value)


def test_stale_library_names_the_build_command(built, monkeypatch):
    monkeypatch.setattr(firmware_simavr, "library_status",
                        lambda: "libcc_simavr.so stale (its sources changed since the build)")
    with pytest.raises(firmware_simavr.FirmwareBuildError, match="libcc_simavr.so stale") as exc:
        firmware_simavr.check("complementary")
    assert f"run `{BUILD_COMMAND}`" in str(exc.value)


def test_real_library_status_sees_a_changed_source(tmp_path, monkeypatch):
    """make -q against the real Makefile: an output older than a source is stale."""
    if firmware_simavr.shutil.which("make") is None:
        pytest.skip("make missing")
    monkeypatch.setattr(firmware_simavr, "BUILD", tmp_path)
    monkeypatch.setattr(firmware_simavr, "LIBRARY", tmp_path / "libcc_simavr.so")
    assert "missing" in firmware_simavr.library_status()
    (tmp_path / "libcc_simavr.so").write_bytes(b"")
    import os
    os.utime(tmp_path / "libcc_simavr.so", (1, 1))               # older than every source
    assert "stale" in firmware_simavr.library_status()


@pytest.mark.parametrize("argv", [["emu", "--iface", "lo", "--firmware", "simavr"],
                                  ["demo", "--firmware", "simavr", "--duration", "0.1"]])
def test_commands_stop_with_one_line(built, monkeypatch, capsys, tmp_path, argv):
    from cranecat.cli.main import main
    (built / "pio" / "input_slave" / "program.elf").unlink()
    monkeypatch.setattr(firmware_simavr, "_loaded", None)
    monkeypatch.chdir(tmp_path)
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == EXIT_IO and len(err) == 1, err
    assert "input_slave/program.elf missing" in err[0] and BUILD_COMMAND in err[0]
