"""`cranecat sim` end to end: files, JSON summary, clean errors."""
import json

from cranecat.cli.main import main


def test_sim_json_and_files(tmp_path, capsys):
    code = main(["sim", "--scenario", "path", "--controller", "cranecat", "--out", str(tmp_path),
                 "--duration", "5", "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["controller"] == "cranecat" and summary["cycles"] == 501
    assert set(summary["task_error"]["max_m"]) == {"x", "y", "z", "overall"}
    assert summary["task_error"]["max_m"]["overall"] < 0.01
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["path_cranecat.csv", "path_cranecat.mcap", "path_cranecat_cartesian.png",
                     "path_cranecat_joints.png", "path_cranecat_summary.json", "path_cranecat_theta.png",
                     "path_cranecat_valves.png"]
    header = (tmp_path / "path_cranecat.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["t", "mode", "sensors_ok"]
    assert len((tmp_path / "path_cranecat.csv").read_text().splitlines()) == 502


def test_joystick_script_text_summary(tmp_path, capsys):
    assert main(["sim", "--scenario", "joystick-script", "--controller", "seed", "--out", str(tmp_path),
                 "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "tracking error" in out and "max" in out


def test_bad_input_is_a_clean_error(tmp_path, capsys):
    assert main(["sim", "--scenario", "path", "--controller", "seed", "--out", str(tmp_path), "--dt", "0.02"]) == 2
    assert "--dt must be 0.01 or 0.001" in capsys.readouterr().err
    bad = tmp_path / "plant.toml"
    bad.write_text("[servo]\ntime_constant_s = 0.03\n")
    assert main(["sim", "--scenario", "path", "--controller", "seed", "--out", str(tmp_path),
                 "--plant", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "cranecat: error:" in err and "missing section [valve.slew]" in err and "Traceback" not in err
    assert main(["sim", "--scenario", "path", "--controller", "seed", "--out", str(tmp_path),
                 "--config", str(tmp_path / "missing.toml")]) == 2
    assert "cannot read controller config" in capsys.readouterr().err
