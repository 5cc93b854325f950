"""scripts/studies/input_quench.py: an observation's lit cells and the untrained network's own
wandering under a held input."""

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import STUDIES, load_study

from chaos_mj.training import RunConfig

held_input_wandering = load_study("input_quench").held_input_wandering
ROOT = Path(__file__).resolve().parents[1]
SCRIPT = STUDIES / "input_quench.py"


@pytest.mark.parametrize("seed", [0, 3])
def test_the_rooms_lit_wall_ring_quenches_the_wandering(seed):
    config = RunConfig(task="rooms", seed=seed)
    seen = held_input_wandering(config, steps=100, settle=30)
    dark = held_input_wandering(config, ("walls",), steps=100, settle=30)
    assert seen["lit_cells"] > 72 > dark["lit_cells"]  # the wall ring lights (nearly) every cell
    assert dark["input_sum"] < seen["input_sum"] / 5
    assert dark["output_change"] > 2 * seen["output_change"] > 0
    assert dark["saturation"] < seen["saturation"]


def test_a_part_the_task_has_not_is_one_error_line():
    result = subprocess.run([sys.executable, str(SCRIPT), "--seeds", "0", "--dark", "doors",
                             "--steps", "5", "--settle", "0"],
                            capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines()[-1] == (
        "input_quench: error: --dark doors: no part of the task's observation "
        "(its parts: goal, button, walls)")
