"""Every run recorded: MCAP files that open with the mcap reader, validate against their JSON
schemas, survive Ctrl-C and SIGKILL, and `cranecat log` reads them back."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import jsonschema
import pytest
from mcap.reader import make_reader

from cranecat.cli.main import main
from cranecat.pdo import codec
from cranecat.record import LoopHooks, Recorder, read_recording
from cranecat.record.schemas import TOPICS
from cranecat.sim.runner import simulate

REPO = Path(__file__).resolve().parents[2]
CRANECAT = [sys.executable, "-m", "cranecat"]


def validate_all(rec) -> int:
    n = 0
    for topic, messages in rec.messages.items():
        validator = jsonschema.Draft202012Validator(rec.schemas[topic])
        for m in messages:
            validator.validate(m)
            n += 1
    return n


@pytest.fixture(scope="module")
def joystick_recording(tmp_path_factory):
    """The scripted joystick session (Manual, Auto, a stuck ToF at 19 s) recorded in-process."""
    path = tmp_path_factory.mktemp("rec") / "joystick.mcap"
    hooks = LoopHooks([Recorder(path)])
    result = simulate("joystick-script", "cranecat", hooks=hooks)
    hooks.stop("finished")
    return path, result


def test_file_opens_with_the_mcap_reader_and_every_message_validates(joystick_recording):
    path, result = joystick_recording
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        topics = {ch.topic for ch in summary.channels.values()}
        assert topics == set(TOPICS)
        counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
    cycles = len(result.log)
    for topic in ("/pdo/frames", "/pdo/decoded", "/controller/state", "/operator/input", "/sim/truth"):
        assert counts[topic] == cycles
    rec = read_recording(path)
    assert rec.complete and rec.problem is None and rec.end_reason == "finished"
    assert validate_all(rec) == sum(counts.values())
    assert rec.metadata["run"]["scenario"] == "joystick-script"


def test_recording_equals_the_cycle_log(joystick_recording):
    path, result = joystick_recording
    rec = read_recording(path)
    states = rec.topic("/controller/state")
    c = result.log.columns
    assert [s["cycle"] for s in states] == list(range(len(result.log)))
    for i in (0, 700, 1500, len(states) - 1):
        assert states[i]["t"] == c["t"][i]
        assert states[i]["counts"] == [c[f"cmd{j}"][i] for j in range(1, 7)]
        assert states[i]["q"] == [c[f"q{j}"][i] for j in range(1, 5)]
    # The raw frames are the PDO bytes of the decoded records.
    frame, decoded = rec.topic("/pdo/frames")[900], rec.topic("/pdo/decoded")[900]
    assert codec("input_slave", "tx").decode_fast(bytes.fromhex(frame["in"]["input_slave"])) == pytest.approx(
        {k: (v if v is not None else float("nan")) for k, v in decoded["in"]["input_slave"].items()}, nan_ok=True)
    assert bytes.fromhex(frame["out"]["output_slave"]) == codec("output_slave", "rx").encode_fast(
        decoded["out"]["output_slave"])


def test_mode_changes_and_the_sensor_fault_are_events(joystick_recording):
    rec = read_recording(joystick_recording[0])
    kinds = [(e["kind"], e["detail"]) for e in rec.topic("/bus/events")]
    assert ("mode", "idle -> manual") in kinds and ("mode", "manual -> auto") in kinds
    sensors = [e for e in rec.topic("/bus/events") if e["kind"] in ("sensors-lost", "sensors-ok")]
    assert sensors[0]["kind"] == "sensors-lost" and 19.0 < sensors[0]["t"] < 20.0   # the ToF sticks at 19 s
    assert sensors[-1]["kind"] == "sensors-lost"                                    # and stays stuck


def test_log_command_summary_csv_and_plots(joystick_recording, tmp_path, capsys):
    path, result = joystick_recording
    assert main(["log", str(path), "--csv", str(tmp_path / "csv"), "--plots", str(tmp_path / "plots")]) == 0
    out = capsys.readouterr().out
    assert "complete; end: finished" in out and f"{len(result.log)} cycles" in out
    assert "sensors-lost" in out
    state_csv = (tmp_path / "csv" / "controller_state.csv").read_text().splitlines()
    assert len(state_csv) == len(result.log) + 1 and state_csv[0].startswith("cycle,t,mode")
    pngs = sorted(p.name for p in (tmp_path / "plots").iterdir())
    assert pngs == [f"joystick-script_cranecat_{n}.png" for n in ("cartesian", "joints", "theta", "timing", "valves")]
    assert all((tmp_path / "plots" / n).stat().st_size > 20_000 for n in pngs)


def test_log_of_a_non_recording_is_a_clean_error(tmp_path, capsys):
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"not an mcap file at all")
    assert main(["log", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "not an MCAP recording" in err and "Traceback" not in err
    assert main(["log", str(tmp_path / "missing.mcap")]) == 1


def _start_realtime_sim(tmp_path, record: Path) -> subprocess.Popen:
    return subprocess.Popen(CRANECAT + ["sim", "--scenario", "heave", "--realtime", "--out", str(tmp_path),
                                        "--no-plots", "--record", str(record)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=REPO,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})


def _wait_for_size(path: Path, size: int, proc, timeout=30.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and path.stat().st_size > size:
            return
        assert proc.poll() is None, proc.stderr.read().decode()
        time.sleep(0.1)
    raise AssertionError(f"{path} did not grow past {size} bytes")


def test_a_killed_run_is_readable_up_to_the_kill(tmp_path):
    record = tmp_path / "killed.mcap"
    proc = _start_realtime_sim(tmp_path, record)
    try:
        _wait_for_size(record, 60_000, proc)
        time.sleep(0.7)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    rec = read_recording(record)
    assert not rec.complete and "end" not in rec.metadata
    states = rec.topic("/controller/state")
    # Realtime at 10 ms: well over a second had passed; a kill loses at most the last chunk (0.25 s).
    assert len(states) > 100
    assert [s["cycle"] for s in states] == list(range(len(states)))
    validate_all(rec)
    assert main(["log", str(record)]) == 0


def test_ctrl_c_finishes_the_file(tmp_path):
    record = tmp_path / "interrupted.mcap"
    proc = _start_realtime_sim(tmp_path, record)
    try:
        _wait_for_size(record, 30_000, proc)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    assert proc.returncode == 130
    rec = read_recording(record)
    assert rec.complete and rec.end_reason == "interrupted"
    assert rec.topic("/bus/events")[-1]["kind"] == "loop-stop"
    validate_all(rec)


def test_no_record_and_record_exclude_each_other(tmp_path, capsys):
    assert main(["sim", "--scenario", "path", "--duration", "0.5", "--out", str(tmp_path), "--no-plots",
                 "--no-record"]) == 0
    assert not list(tmp_path.glob("*.mcap"))
    assert main(["sim", "--scenario", "path", "--duration", "0.5", "--out", str(tmp_path), "--no-plots",
                 "--no-record", "--record", str(tmp_path / "r.mcap")]) == 2
    assert "exclude each other" in capsys.readouterr().err


def test_a_fault_in_the_loop_still_ends_the_file(tmp_path, monkeypatch):
    """An exception inside the loop: the station ends the recording with the fault as reason."""
    import argparse

    from cranecat.hmi.station import add_arguments, operator_station
    from cranecat.sim import scenarios

    parser = argparse.ArgumentParser()
    add_arguments(parser, "x")
    args = parser.parse_args([])
    real = scenarios.path_scenario

    def faulty(config):
        scenario = real(config)
        base = scenario.operator

        def operator(t):
            if t >= 1.0:
                raise RuntimeError("operator device vanished")
            return base(t)
        scenario.operator = operator
        return scenario

    monkeypatch.setattr(scenarios, "path_scenario", faulty)
    path = tmp_path / "fault.mcap"
    with pytest.raises(RuntimeError, match="vanished"):
        with operator_station(args, path) as hooks:
            simulate("path", "cranecat", hooks=hooks)
    rec = read_recording(path)
    assert rec.complete and rec.end_reason == "fault: RuntimeError: operator device vanished"
    assert len(rec.topic("/controller/state")) == 100
    validate_all(rec)
