"""The variant evidence table's sweep file (scripts/studies/variant_table.json): it lists
every shipped (robot, scene) pair that docs/variants.md offers, and the documented command
sequence (sweep, then evaluate) runs on it, here on a tiny budget."""

import json
from pathlib import Path

from chaos_mj.cli import main
from chaos_mj.tasks import variants

TABLE = Path(__file__).resolve().parent.parent / "scripts" / "studies" / "variant_table.json"
OFFERED = {("four_wheeled", "arena"), ("two_wheeled_rover", "terrain"), ("four_wheeled", "terrain"),
           ("four_wheeled", "heights")}
NOT_OFFERED = {("two_wheeled", "terrain")}
"""The paper's robot climbs the terrain only at an angle (its rigid casters): the terrain's
two-wheeler is two_wheeled_rover (docs/variants.md)."""


def pairs() -> set[tuple[str, str]]:
    configs = json.loads(TABLE.read_text())["configs"]
    return {(c["task_options"]["robot"], c["task_options"]["scene"]) for c in configs}


def test_the_table_lists_every_offered_pair_and_every_shipped_robot():
    listed = pairs()
    assert OFFERED <= listed and not NOT_OFFERED & listed
    # two_wheeled in the arena is the paper's task itself (its ten seeds: docs/results.md)
    assert {robot for robot, _ in listed} | {"two_wheeled"} == set(variants.robot_names())
    assert {scene for _, scene in listed} | {"arena"} == set(variants.scene_names())
    heights = [c for c in json.loads(TABLE.read_text())["configs"]
               if c["task_options"]["scene"] == "heights"]
    # three rings folded into one 2.5-D scan per sensor: 144 inputs, as on the arena
    assert all(c["task_options"]["sensor_elevations"] == [0, 15, -15]
               and c["task_options"]["merge_rings"] is True for c in heights)


def test_the_documented_sequence_runs_on_a_tiny_budget(tmp_path, capsys):
    out, scores = tmp_path / "table", tmp_path / "scores.json"
    assert main(["sweep", "--config", str(TABLE), "--seeds", "0", "--episodes", "2",
                 "--task-option", "time_limit_steps=10", "--quiet", "--out", str(out)]) == 0
    assert main(["evaluate", str(out), "--layouts", "2", "--json", str(scores)]) == 0
    rows = json.loads(scores.read_text())
    assert {(r["task_options"]["robot"], r["task_options"]["scene"]) for r in rows} == pairs()
    assert all(r["episodes"] == 2 and 0.0 <= r["frozen"] <= 1.0 for r in rows)
