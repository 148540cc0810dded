"""Every command with the bad arguments a new user tries: one line on stderr, no traceback,
the documented exit code (cranecat.errors, docs/cli.md), and no file written."""
from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import pytest

from cranecat.cli import eeprom as eeprom_cli
from cranecat.cli.main import main
from cranecat.cli.summary import check_bus_faults, print_summary
from cranecat.errors import EXIT_BUS, EXIT_INPUT, EXIT_IO, BusFault, CranecatError
from cranecat.ethercat.cyclic import RttSummary

REPO = Path(__file__).resolve().parents[2]
SLAVES = (REPO / "esi" / "slaves.yaml").read_text()
NO_IFACE = "nope0"        # no such network interface


def _too_many_entries_yaml(tmp: Path) -> Path:
    """The real YAML with 20 more 16-bit flag words in the input PDO: 320 more SII entries."""
    words = "".join(
        f"        - {{name: flags{w}, type: UINT, bits: ["
        + ", ".join(f"{{name: f{w}_{b}, bit: {b}}}" for b in range(16)) + "]}\n"
        for w in range(20))
    anchor = "      entries:\n        - {name: sample_counter"
    assert anchor in SLAVES
    text = SLAVES.replace(anchor, "      entries:\n" + words + "        - {name: sample_counter", 1)
    text = text.replace("  eeprom_bytes: 4096\n", "  eeprom_bytes: 4096\n  max_pdo_bytes: 1024\n", 1)
    path = tmp / "many.yaml"
    path.write_text(text)
    return path


def _prepare(tmp: Path) -> None:
    (tmp / "a_file").write_text("")
    _too_many_entries_yaml(tmp)


def _cases(tmp: Path) -> list[tuple[str, list[str], int]]:
    """(id, argv, exit code); the files named live in `tmp` (made by _prepare)."""
    a_file = tmp / "a_file"
    many = tmp / "many.yaml"
    return [
        ("demo_out_proc", ["demo", "--sim", "--out", "/proc/nope"], EXIT_IO),
        ("demo_out_proc_bus", ["demo", "--out", "/proc/nope"], EXIT_IO),
        ("demo_out_not_dir", ["demo", "--sim", "--out", str(a_file / "sub")], EXIT_IO),
        ("sim_out_not_dir", ["sim", "--scenario", "path", "--out", str(a_file / "sub")], EXIT_IO),
        ("sim_out_proc", ["sim", "--scenario", "path", "--out", "/proc/nope"], EXIT_IO),
        ("sim_plant_missing", ["sim", "--scenario", "path", "--out", str(tmp / "o"),
                               "--plant", str(tmp / "missing.toml")], EXIT_INPUT),
        ("sim_config_missing", ["sim", "--scenario", "path", "--out", str(tmp / "o"),
                                "--config", str(tmp / "missing.toml")], EXIT_INPUT),
        ("sim_duration_negative", ["sim", "--scenario", "path", "--out", str(tmp / "o"),
                                   "--duration", "-1"], EXIT_INPUT),
        ("sim_duration_nan", ["sim", "--scenario", "path", "--out", str(tmp / "o"),
                              "--duration", "nan"], EXIT_INPUT),
        ("demo_duration_negative", ["demo", "--sim", "--out", str(tmp / "o"), "--duration", "-1"], EXIT_INPUT),
        ("run_duration_negative", ["run", "--iface", NO_IFACE, "--duration", "-1"], EXIT_INPUT),
        ("run_config_missing", ["run", "--iface", NO_IFACE, "--config", str(tmp / "missing.toml")], EXIT_INPUT),
        ("run_out_proc", ["run", "--iface", NO_IFACE, "--out", "/proc/nope"], EXIT_IO),
        ("run_max_bus_errors", ["run", "--iface", NO_IFACE, "--max-bus-errors", "-1"], EXIT_INPUT),
        ("gen_too_many_entries", ["gen", "--yaml", str(many), "--out", str(tmp / "o")], EXIT_INPUT),
        ("gen_yaml_missing", ["gen", "--yaml", str(tmp / "missing.yaml"), "--out", str(tmp / "o")], EXIT_INPUT),
        ("gen_out_proc", ["gen", "--yaml", str(REPO / "esi" / "slaves.yaml"), "--out", "/proc/nope"], EXIT_IO),
        ("diag_port_missing", ["diag", "--port", "/dev/ttyNOPE"], EXIT_IO),
        ("diag_port_missing_duration", ["diag", "--port", "/dev/ttyNOPE", "--duration", "1"], EXIT_IO),
        ("diag_duration_negative", ["diag", "--port", "loop://", "--duration", "-1"], EXIT_INPUT),
        ("scan_no_iface", ["scan", "--iface", NO_IFACE], EXIT_IO),
        ("run_no_iface", ["run", "--iface", NO_IFACE, "--duration", "1"], EXIT_IO),
        ("eeprom_no_iface", ["eeprom", "read", "--iface", NO_IFACE, "--slave", "1"], EXIT_IO),
        ("eeprom_verify_no_iface", ["eeprom", "verify", "--iface", NO_IFACE, "--slave", "1"], EXIT_IO),
        ("eeprom_slave_zero", ["eeprom", "read", "--iface", NO_IFACE, "--slave", "0"], EXIT_INPUT),
        ("eeprom_image_missing", ["eeprom", "verify", "--iface", NO_IFACE, "--slave", "1",
                                  str(tmp / "missing.bin")], EXIT_INPUT),
        ("eeprom_read_out_proc", ["eeprom", "read", "--iface", NO_IFACE, "--slave", "1", "/proc/nope.bin"],
         EXIT_IO),
        ("emu_no_iface", ["emu", "--iface", NO_IFACE], EXIT_IO),
    ]


CASE_IDS = [case[0] for case in _cases(Path("unused"))]


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


@pytest.mark.parametrize("case_id", CASE_IDS)
def test_bad_argument_one_line_exit_code_no_file(case_id, tmp_path, monkeypatch, capsys):
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    _prepare(inputs)
    work = tmp_path / "work"
    work.mkdir()
    _, argv, code = next(case for case in _cases(inputs) if case[0] == case_id)
    monkeypatch.chdir(work)                  # default --out places land here if anything leaks
    before = _files(tmp_path)
    rc = main(argv)
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert rc == code, err
    assert len(lines) == 1 and lines[0].startswith("cranecat: error: "), err
    assert "Traceback" not in err
    assert _files(tmp_path) == before, "a bad argument must not write anything"


def test_no_traceback_in_a_real_process(tmp_path):
    """The same through the console entry point (what a user runs)."""
    proc = subprocess.run([sys.executable, "-m", "cranecat", "sim", "--scenario", "path", "--out", "/proc/nope"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == EXIT_IO
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert not list(tmp_path.iterdir())


def test_every_user_facing_exception_is_a_cranecat_error():
    from cranecat.control import ConfigError
    from cranecat.diag.link import DiagLinkError
    from cranecat.diag.protocol import LineError
    from cranecat.emu.cli_args import EmuStartError
    from cranecat.emu.frame import FrameError, NotDatagrams
    from cranecat.emu.server import ControlSocketError
    from cranecat.esi.sii import SiiError
    from cranecat.esi.yamlsrc import SpecError
    from cranecat.sandbox.emulator import EmulatorError
    from cranecat.ethercat.errors import (EepromError, EtherCatError, InterfaceError, NoSlavesError,
                                          NotConfiguredError, SegmentMismatchError, StateError)
    from cranecat.netns import NamespaceError
    from cranecat.kinematics.inverse import IKError, NonFiniteInput, OutOfReach
    from cranecat.kinematics.sensors import KnuckleDomainError
    from cranecat.pdo.codec import PdoLengthError, PdoValueError
    from cranecat.plant import PlantParamsError
    from cranecat.cli.main import CliError

    classes = [ConfigError, DiagLinkError, LineError, EmuStartError, FrameError, NotDatagrams,
               ControlSocketError, SiiError, SpecError, EmulatorError, EepromError, EtherCatError,
               InterfaceError, NoSlavesError, NotConfiguredError, SegmentMismatchError, StateError,
               NamespaceError, IKError, NonFiniteInput, OutOfReach, KnuckleDomainError, PdoLengthError,
               PdoValueError, PlantParamsError, CliError]
    for cls in classes:
        assert issubclass(cls, CranecatError), cls
    assert InterfaceError("x").exit_code == EXIT_IO      # the same code from scan, run, eeprom, emu
    assert StateError("x").exit_code == EXIT_BUS
    assert issubclass(ConfigError, ValueError) and issubclass(ControlSocketError, OSError)


def _summary(samples: int) -> dict:
    nan = float("nan")
    stats = {"max_m": {"overall": nan}, "rms_m": {"overall": nan}, "samples": samples}
    return {"controller": "cranecat", "scenario": "joystick-manual", "dt": 0.01, "cycles": 500,
            "duration_s": 5.0, "task_error": None, "tracking_error": stats}


def test_manual_run_summary_says_n_a_not_nan(capsys):
    """`run --mode manual` has no Auto cycle: the tracking error is n/a, not 'rms nan'."""
    print_summary(_summary(0), transport="EtherCAT on eth0", basis="measured tool point")
    out = capsys.readouterr().out
    assert "nan" not in out
    assert "tracking error (reference - measured, Auto): n/a (no Auto cycles)" in out
    assert "task error (ground frame, measured tool point): n/a" in out


def test_short_demo_prints_no_zero_error(tmp_path, capsys):
    """`demo --sim --duration 2`: Auto starts in the last cycle; no '0.00 mm' figure."""
    assert main(["demo", "--sim", "--duration", "2", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "0.00 mm" not in out and "nan" not in out
    assert "tracking error (reference - measured, Auto): n/a (only 1 cycle" in out


def _bus(wkc_errors: int) -> RttSummary:
    return RttSummary(cycles=1000, wkc_errors=wkc_errors, lost_frames=wkc_errors // 2, late_frames=0,
                      min_us=1, p50_us=1, p90_us=1, p99_us=1, p999_us=1, max_us=1, mean_us=1)


def test_many_wkc_errors_are_a_bus_fault():
    check_bus_faults(_bus(10), 10)                  # at the threshold: still exit 0
    with pytest.raises(BusFault) as info:
        check_bus_faults(_bus(200), 10)
    assert info.value.exit_code == EXIT_BUS and "200 WKC errors" in str(info.value)


def test_run_report_exits_3_over_the_threshold(capsys):
    from types import SimpleNamespace

    from cranecat.cli.run import report

    result = SimpleNamespace(summary=_summary(0), bus=_bus(200), events=[], files=[])
    assert report(SimpleNamespace(**{**result.__dict__, "bus": _bus(0)}), "EtherCAT", 10) == 0
    with pytest.raises(BusFault):
        report(result, "EtherCAT", 10)
    assert "WKC errors 200" in capsys.readouterr().out


def test_eeprom_progress_writes_no_carriage_return_into_a_log(monkeypatch):
    log = io.StringIO()                       # not a terminal
    monkeypatch.setattr(sys, "stderr", log)
    bar = eeprom_cli._ProgressBar("write", enabled=True)
    for done in range(0, 4097, 512):
        bar(done, 4096)
    assert "\r" not in log.getvalue()
    assert log.getvalue() == "write: 4096/4096 B\n"


def test_run_help_names_the_files_it_writes(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "log.csv" not in out
    assert "SCENARIO_CONTROLLER.csv" in out and "SCENARIO_CONTROLLER_summary.json" in out


def test_setup_without_root_or_sudo_says_what_to_do(tmp_path):
    """A user without root and without sudo gets told what to run, not 'sudo: command not found'."""
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "id").write_text("#!/bin/sh\necho 1000\n")
    (fake / "dpkg-query").write_text("#!/bin/sh\nexit 1\n")        # every package missing
    for tool in ("id", "dpkg-query"):
        (fake / tool).chmod(0o755)
    # Only the few tools the script's first step needs; no sudo among them.
    for tool in ("bash", "dirname", "grep", "printf", "pwd"):
        real = subprocess.run(["bash", "-c", f"command -v {tool}"], capture_output=True, text=True).stdout.strip()
        if real.startswith("/"):
            (fake / tool).symlink_to(real)
    proc = subprocess.run([str(fake / "bash"), str(REPO / "tools" / "setup.sh")], capture_output=True,
                          text=True, env={"PATH": str(fake), "HOME": str(tmp_path)}, timeout=60)
    assert proc.returncode == 1
    assert "command not found" not in proc.stderr
    assert "sudo is not available" in proc.stderr and "apt-get install" in proc.stderr
