"""scripts/wall_turn.py: a robot pushing against a wall can spin but not arc away from it."""

import subprocess
import sys
from pathlib import Path

import pytest

from chaos_mj.experiments.wall_turn import hold_command

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "wall_turn.py"


def test_an_arc_turns_in_the_open_and_stalls_at_the_wall_where_a_spin_does_not():
    arc, spin = (0.5, 0.25), (0.3, -0.3)
    open_arc, wall_arc = hold_command(arc, 30, at_wall=False), hold_command(arc, 30, at_wall=True)
    # left faster than right: clockwise (negative) in the open, by about the kinematic rate
    assert open_arc["turn_deg"] < -90 and open_arc["distance"] > 1.0
    # the documented stall (docs/learning_history.md): under a tenth of that at the wall
    assert abs(wall_arc["turn_deg"]) < 0.1 * abs(open_arc["turn_deg"])
    assert wall_arc["distance"] < 0.2
    open_spin = hold_command(spin, 30, at_wall=False)
    wall_spin = hold_command(spin, 30, at_wall=True)
    assert open_spin["turn_deg"] < -90
    assert wall_spin["turn_deg"] == pytest.approx(open_spin["turn_deg"], rel=0.1)


@pytest.mark.parametrize("flags", [["--left", "0.7"], ["--right", "nan"], ["--steps", "0"]])
def test_bad_commands_are_one_error_line(flags):
    result = subprocess.run([sys.executable, str(SCRIPT), *flags], capture_output=True,
                            text=True, cwd=ROOT)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1].startswith("wall_turn.py: error: ")


def test_a_bad_robot_file_is_one_error_line(tmp_path):
    result = subprocess.run([sys.executable, str(SCRIPT), "--robot", str(tmp_path / "no.xml")],
                            capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 2
    assert result.stderr.strip().startswith("wall_turn: error:")
    assert len(result.stderr.strip().splitlines()) == 1
