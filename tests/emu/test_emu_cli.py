"""`cranecat emu` / `python -m cranecat.emu` command-line behaviour without a network."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from cranecat.cli.main import build_parser


def test_cli_registers_emu_with_documented_defaults():
    args = build_parser().parse_args(["emu", "--iface", "veth0"])
    assert (args.iface, args.app, args.al_mode, args.rt_priority, args.app_period_ms) == (
        "veth0", "plant", "emulation", 20, 1.0)
    assert args.func is not None


def test_missing_image_is_a_user_error(tmp_path):
    done = subprocess.run([sys.executable, "-m", "cranecat.emu", "--iface", "nosuchif0", "--app", "loopback",
                           "--sii-input", str(tmp_path / "none.bin")], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "SII image for input_slave not found" in done.stderr


@pytest.mark.skipif(os.geteuid() != 0, reason="raw sockets need root / CAP_NET_RAW")
def test_unknown_interface_is_a_user_error():
    done = subprocess.run([sys.executable, "-m", "cranecat", "emu", "--iface", "nosuchif0", "--app", "loopback"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 1          # no such interface: a device error, as in scan / run / eeprom
    assert "cranecat: error: cannot serve interface 'nosuchif0'" in done.stderr


def test_bad_control_socket_path_is_named_before_any_interface_is_opened(tmp_path):
    done = subprocess.run([sys.executable, "-m", "cranecat.emu", "--iface", "nosuchif0", "--app", "loopback",
                           "--control", str(tmp_path / "missing-dir" / "ctl.sock")],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 1          # an output place that cannot be created: I/O error
    assert "cannot create control socket" in done.stderr


def test_a_bad_box_script_line_is_named_with_file_and_line(tmp_path):
    script = tmp_path / "box.txt"
    script.write_text("0.5 manual_selector 1\n1.0 left_x\n")
    done = subprocess.run([sys.executable, "-m", "cranecat.emu", "--iface", "nosuchif0", "--app", "loopback",
                           "--box-script", str(script)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert f"{script}:2: expected `T_S SIGNAL VALUE`" in done.stderr and "Traceback" not in done.stderr


def test_the_bench_has_no_box_to_script(tmp_path):
    done = subprocess.run([sys.executable, "-m", "cranecat.emu", "--iface", "nosuchif0", "--segment", "bench",
                           "--box-script", str(tmp_path / "box.txt")], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "need the crane segment" in done.stderr


def test_an_unknown_box_signal_in_the_script_is_refused_at_start(tmp_path):
    script = tmp_path / "box.txt"
    script.write_text("0.5 manual_selector 1\n\n2 left_z 100\n")
    done = subprocess.run([sys.executable, "-m", "cranecat.emu", "--iface", "nosuchif0", "--app", "loopback",
                           "--box-script", str(script)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and f"{script}:3: unknown box signal 'left_z'" in done.stderr
