"""The pieces of the operator station without a browser: switches, crane drawing, options."""
import math

import pytest

from cranecat.cli.main import main
from cranecat.control.joystick import OperatorInput
from cranecat.hmi.commands import SwitchBoard
from cranecat.hmi.snapshot import crane_points
from cranecat.kinematics import forward_xyz
from cranecat.record import LoopHooks, Observer
from cranecat.sim.runner import simulate


def test_switch_overrides_the_operator_from_the_next_apply_until_released():
    board = SwitchBoard()
    op = OperatorInput(auto=True, heave=True)
    assert board.apply(op) is op                      # nothing set: the scenario's input as is
    assert board.submit("heave", False)
    assert board.apply(op).heave is False and board.apply(op).auto is True
    assert board.take_applied() == ["heave = False"] and board.take_applied() == []
    board.submit("heave", None)
    assert board.apply(op).heave is True              # handed back to the scenario


def test_switch_queue_is_bounded_and_checks_names_and_values():
    board = SwitchBoard(limit=3)
    assert all(board.submit("path_mode", True) for _ in range(3))
    assert not board.submit("path_mode", False) and board.rejected == 1
    with pytest.raises(ValueError, match="unknown switch"):
        board.submit("valves", True)
    with pytest.raises(ValueError, match="true, false or null"):
        board.submit("heave", "yes")


class Switcher(Observer):
    """Flips Heave off from the 'page' at cycle 300, like the server thread would."""

    def __init__(self, board):
        self.board = board
        self.seen = []

    def cycle(self, c):
        if c.k == 300:
            self.board.submit("heave", False)
        self.seen.append((c.k, c.op.heave, c.out.heave_active))


def test_a_switch_acts_in_the_next_cycle():
    board = SwitchBoard()
    switcher = Switcher(board)
    hooks = LoopHooks([switcher], board)
    simulate("heave", "cranecat", duration_s=4.0, hooks=hooks)
    by_k = {k: (heave, active) for k, heave, active in switcher.seen}
    assert by_k[300] == (True, True)
    assert by_k[301] == (False, False)                  # one cycle later the controller has it
    assert all(not by_k[k][0] for k in range(301, 400))
    assert any(e[2] == "hmi-command" and e[0] == 301 for e in hooks.last_events)


@pytest.mark.parametrize("q", [(0.0, 0.0, 1.0, 0.0), (0.7, -0.5, 1.8, 0.15), (-1.2, 0.4, 0.3, 0.05)])
def test_crane_drawing_ends_at_the_forward_kinematics_tool_point(q):
    tool = crane_points(q)[-1]
    assert tool == pytest.approx(forward_xyz(*q), abs=1e-12)
    assert crane_points(q)[0] == (0.0, 0.0, 0.0)
    assert math.isclose(crane_points(q)[1][2], crane_points((0.0,) * 4)[1][2])   # boom pivot height fixed


def test_remote_bind_needs_the_flag_and_a_token(tmp_path, capsys):
    base = ["sim", "--scenario", "path", "--duration", "0.2", "--out", str(tmp_path), "--no-plots", "--hmi"]
    assert main(base + ["--hmi-bind", "0.0.0.0"]) == 2
    assert "--hmi-allow-remote" in capsys.readouterr().err
    assert main(base + ["--hmi-bind", "0.0.0.0", "--hmi-allow-remote"]) == 2
    assert "token of at least 12 characters" in capsys.readouterr().err
    assert main(base + ["--hmi-port", "70000"]) == 2
