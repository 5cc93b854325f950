"""`chaos-mj states`: the internal state at an event fact, on tiny runs of the rooms task and
of reach_avoid (event: the first touch of the obstacle)."""

import csv
import math

import numpy as np
import pytest

from chaos_mj.analysis import states
from chaos_mj.cli import main
from chaos_mj.training import RunConfig, make_agent, make_env


def tiny_run(tmp_path, task, **options):
    run = tmp_path / "run"
    assert main(["train", "--task", task, "--episodes", "2", "--run-dir", str(run), "--quiet",
                 *[f"--task-option={k}={v}" for k, v in options.items()]]) == 0
    return run


def rows(path):
    with open(path, newline="") as f:
        return {row["learner"]: row for row in csv.DictReader(f)}


def test_states_of_a_rooms_run_find_the_press_and_its_phases(tmp_path, capsys):
    # a wide button: an untrained robot presses it within a few steps of most starts
    run = tiny_run(tmp_path, "rooms", time_limit_steps=60, press_radius=3.0)
    capsys.readouterr()
    assert main(["states", str(run), "--episodes", "3"]) == 0
    assert "wrote" in capsys.readouterr().out
    table = rows(run / "states.csv")
    assert set(table) == {"untrained", "trained (episode 2)"}
    for row in table.values():
        assert int(row["steps"]) >= 3 and int(row["events"]) >= 1
        for key in ("gain_at_event", "gain_ordinary", "event_over_ordinary"):
            assert math.isfinite(float(row[key])) and float(row[key]) > 0
        assert math.isfinite(float(row["le_before_event"]))
        assert math.isfinite(float(row["le_after_event"]))
    assert (run / "states.png").stat().st_size > 20_000
    assert "| untrained |" in (run / "states.md").read_text()


def test_states_of_an_earlier_checkpoint_write_to_its_run(tmp_path, capsys):
    run = tiny_run(tmp_path, "rooms", time_limit_steps=30, press_radius=3.0)
    checkpoint = run / "checkpoints" / "ep000000.npz"
    assert checkpoint.is_file()
    capsys.readouterr()
    assert main(["states", str(checkpoint), "--episodes", "2"]) == 0
    assert set(rows(run / "states.csv")) == {"untrained", "trained (episode 0)"}
    assert (run / "states.png").is_file() and not (run / "checkpoints" / "states.png").exists()


def test_phases_events_and_gains_on_a_recording():
    config = RunConfig(task="rooms", task_options={"time_limit_steps": 40, "press_radius": 3.0})
    env = make_env(config)
    agent = make_agent(config, env)
    recording = states.record(env, agent, episodes=2, seed=11)
    n = len(recording.episode)
    assert recording.inputs.shape == (n, 216) and recording.states.shape[0] == n
    column = states.event_column(env.task, None)
    assert env.task.EPISODE_FACTS[column].column == "pressed"
    assert states.phase_names(env.task) == ["before button pressed", "button pressed",
                                            "through door", "goal reached"]
    events = states.event_steps(recording, column)
    phase = states.phase_of(env.task, recording.facts)
    assert len(events) >= 1
    assert all(phase[t] >= 1 and phase[t - 1] == 0 for t in events)  # the press starts phase 1
    gain, at = states.gains(recording)
    assert np.all(gain > 0) and np.all(np.isfinite(gain)) and not np.isin(0, at)
    projected, variance = states.principal_components(recording.states)
    assert projected.shape == (n, 2) and 0 < variance[1] <= variance[0] <= 1


def test_reach_avoid_shaped_input_has_its_event_in_the_obstacle(tmp_path):
    config = RunConfig(task="reach_avoid", task_options={"time_limit_steps": 150,
                                                         "obstacle_radius": 4.0})
    env = make_env(config)
    column = states.event_column(env.task, None)
    assert env.task.EPISODE_FACTS[column].column == "contact_steps"
    recording = states.record(env, make_agent(config, env), episodes=3, seed=5)
    assert recording.inputs.shape[1] == 144
    assert states.phase_names(env.task) == ["before goal reached", "goal reached"]
    summary = states.summarize("untrained", env, make_agent(config, env), recording, column)
    assert summary.events == len(states.event_steps(recording, column))
    assert summary.gain_ordinary > 0 and math.isfinite(summary.le_before_event)


@pytest.mark.parametrize("flags, message", [
    (["--event", "nope"], "--event 'nope' is no fact of task Rooms; its facts: pressed"),
    (["--episodes", "0"], "--episodes must be at least 1"),
])
def test_bad_input_is_one_line(tmp_path, capsys, flags, message):
    run = tiny_run(tmp_path, "rooms", time_limit_steps=20)
    capsys.readouterr()
    assert main(["states", str(run), *flags]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("chaos-mj: error: ") and message in err[0]
