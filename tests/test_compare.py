"""`chaos-mj compare`: a very short comparison writes the tables and the plot."""

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from chaos_mj.cli import compare as compare_command
from chaos_mj.cli import main
from chaos_mj.experiments import compare as compare_module

ROOT = Path(__file__).resolve().parents[1]
COMMAND = [sys.executable, "-m", "chaos_mj.cli", "compare"]


def run_compare(out, agents, env_steps, seeds="2", workers="2", flags=()):
    result = subprocess.run(
        [*COMMAND, "--agents", agents, "--seeds", seeds, "--env-steps",
         str(env_steps), "--out", str(out), "--workers", workers, *flags],
        capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_short_compare_writes_table_and_plot(tmp_path):
    stdout = run_compare(tmp_path, "noise,chaotic", env_steps=1500, seeds="1")
    rows = read_rows(tmp_path / "compare.csv")
    assert [(row["agent"], row["seed"]) for row in rows] == [("chaotic", "0"), ("noise", "0")]
    for row in rows:
        assert 0 < int(row["env_steps"]) <= 1500 and int(row["episodes"]) >= 1
        assert 0.0 <= float(row["success_last100"]) <= 1.0
        assert row["env_steps_to_0.9"] == ""  # 100 episodes never fit in 1500 steps
        # the wall time per env step is the run's wall time (rounded to 0.1 s) over its steps
        assert float(row["wall_ms_per_env_step"]) == pytest.approx(
            1000 * float(row["wall_time_s"]) / int(row["env_steps"]),
            abs=1000 * 0.051 / int(row["env_steps"]) + 1e-3)
    text = (tmp_path / "compare.md").read_text()
    assert "| wall time per env step (ms) |" in text
    assert text in stdout
    # the command that repeats it: the flags that differ from the defaults
    assert (f"`chaos-mj compare --seeds 1 --env-steps 1500 --agents noise,chaotic --out {tmp_path}`"
            in text)
    assert text.count("| chaotic (ChNN") == 1 and text.count("| noise actor-critic") == 1
    assert "PPO" not in text
    assert (tmp_path / "compare.png").stat().st_size > 10_000
    episodes = read_rows(tmp_path / "runs" / "noise-seed0" / "episodes.csv")
    assert int(episodes[-1]["env_steps"]) == int(rows[1]["env_steps"])


def test_task_options_reach_every_learner_and_bad_ones_are_one_line(tmp_path, capsys):
    import json

    run_compare(tmp_path, "noise,chaotic", env_steps=300, seeds="1",
                flags=["--task-option", "goal_drive_floor=0", "--task-option",
                       "time_limit_steps=50"])
    for agent in ("chaotic", "noise"):
        saved = json.loads((tmp_path / "runs" / f"{agent}-seed0" / "config.json").read_text())
        assert saved["run"]["task_options"] == {"goal_drive_floor": 0,
                                                "time_limit_steps": 50}
    rows = read_rows(tmp_path / "compare.csv")
    assert all(int(row["episodes"]) >= 6 for row in rows)  # 50-step episodes at most
    for flags, message in ((["--task-option", "goal_drive_floor=-1"],
                            "goal_drive_floor must be >= 0"),
                           (["--chaotic-set", "actor_eta=-1"], "actor_eta must be >= 0"),
                           (["--noise-set", "bogus=1"], "unknown noise agent config field(s): bogus"),
                           (["--seeds", "two"], "--seeds must be a count or a comma list"),
                           (["--seeds", "0,-1"], "all >= 0"),
                           (["--agents", "chaotic,sac"], "--agents must be a comma list"),
                           (["--env-steps", "0"], "--env-steps must be a positive integer, got '0'"),
                           (["--workers", "x"], "--workers must be a positive integer"),
                           (["--robot", str(tmp_path / "no.xml")], "no.xml")):
        assert main(["compare", "--agents", "chaotic", "--out", str(tmp_path / "bad"),
                     *flags]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("chaos-mj: error: ") and message in err[0]
    assert not (tmp_path / "bad").exists()


def test_learner_fields_reach_their_learner_alone(tmp_path):
    import json

    run_compare(tmp_path, "noise,chaotic", env_steps=300, seeds="1",
                flags=["--chaotic-set", "actor_output_eta_scale=1", "--task-option",
                       "time_limit_steps=50"])
    chaotic = json.loads((tmp_path / "runs" / "chaotic-seed0" / "config.json").read_text())
    noise = json.loads((tmp_path / "runs" / "noise-seed0" / "config.json").read_text())
    assert chaotic["run"]["agent_options"] == {"actor_output_eta_scale": 1}
    assert chaotic["agent_config"]["actor_output_eta_scale"] == 1.0
    assert noise["run"]["agent_options"] == {}
    assert "actor_output_eta_scale=1" in (tmp_path / "compare.md").read_text()


def test_metrics_helpers():
    compare = compare_module
    np.testing.assert_allclose(compare.running_mean([1, 2, 3, 4], window=2), [1, 1.5, 2.5, 3.5])
    episodes = [{compare.SUCCESS: i >= 20, "env_steps": 10 * (i + 1), "steps": 10} for i in range(200)]
    # The window of episodes 11..110 is the first with >= 90 successes: episode 110.
    assert compare.steps_to_success(episodes) == 1100
    assert compare.steps_to_success(episodes[:99]) is None
    assert compare_command.parse_seeds("3") == [0, 1, 2]
    assert compare_command.parse_seeds("4,7") == [4, 7]


def test_a_job_is_a_run_config_and_its_budget(tmp_path):
    """Every learner's job holds the one RunConfig of a run; the actor-critics train it
    stopped at the budget, PPO (no registered learner) is never validated as one."""
    jobs = compare_module.make_jobs(["noise", "ppo"], [0, 4], 500, tmp_path,
                                    presets={"noise": "bptt"},
                                    agent_options={"noise": {"noise_sigma": 0.2}},
                                    task_options={"time_limit_steps": 50})
    assert [(job.agent, job.seed, job.run_dir) for job in jobs] == [
        ("ppo", 0, tmp_path / "runs" / "ppo-seed0"), ("ppo", 4, tmp_path / "runs" / "ppo-seed4"),
        ("noise", 0, tmp_path / "runs" / "noise-seed0"),
        ("noise", 4, tmp_path / "runs" / "noise-seed4")]
    assert all(job.config.task_options == {"time_limit_steps": 50} for job in jobs)
    trained = compare_module.run_config(jobs[3])
    assert (trained.agent, trained.preset, trained.agent_options, trained.seed) == (
        "noise", "bptt", {"noise_sigma": 0.2}, 4)
    assert trained.episodes == trained.max_env_steps == trained.checkpoint_every == 500
    assert compare_module.setting_text(jobs, 2).startswith(
        "Noise preset `bptt`, noise_sigma=0.2, PPO with Stable-Baselines3's defaults. ")


def test_the_recurrent_baseline_is_an_agent_like_ppo(tmp_path):
    """RecurrentPPO (sb3-contrib's MlpLstmPolicy), the memory baseline, is a baseline job as
    PPO is: run first, never validated as a learner, its settings stated."""
    jobs = compare_module.make_jobs(["chaotic", "recurrent_ppo", "ppo"], [1], 500, tmp_path)
    assert [job.agent for job in jobs] == ["recurrent_ppo", "ppo", "chaotic"]
    assert [job.is_baseline for job in jobs] == [True, True, False]
    assert jobs[0].run_dir == tmp_path / "runs" / "recurrent_ppo-seed1"
    text = compare_module.setting_text(jobs, 2)
    assert text.startswith("Chaotic preset `default`, PPO with Stable-Baselines3's defaults, "
                           "RecurrentPPO (MlpLstmPolicy) with sb3-contrib's defaults. ")
    assert compare_module.LABELS["recurrent_ppo"] == "RecurrentPPO (sb3-contrib, LSTM)"
    assert "recurrent_ppo" in compare_command.AGENTS


def test_a_missing_baseline_library_is_one_line(tmp_path, capsys, monkeypatch):
    """Without sb3-contrib (or Stable-Baselines3), asking for its baseline stops before any
    run, naming what to install."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "sb3_contrib" else real(name, *a))
    assert main(["compare", "--agents", "chaotic,recurrent_ppo", "--env-steps", "100",
                 "--seeds", "1", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        "chaos-mj: error: recurrent_ppo needs sb3_contrib: pip install torch (CPU build)")
    assert not (tmp_path / "out" / "runs").exists()


def test_short_compare_with_recurrent_ppo(tmp_path):
    pytest.importorskip("sb3_contrib")
    run_compare(tmp_path, "recurrent_ppo", env_steps=2000, seeds="1", workers="1")
    rows = read_rows(tmp_path / "compare.csv")
    assert [row["agent"] for row in rows] == ["recurrent_ppo"]
    assert 0 < int(rows[0]["env_steps"]) <= 2000 and int(rows[0]["episodes"]) >= 2
    assert "| RecurrentPPO (sb3-contrib, LSTM)" in (tmp_path / "compare.md").read_text()


def test_short_compare_with_ppo(tmp_path):
    pytest.importorskip("stable_baselines3")
    run_compare(tmp_path, "ppo,noise", env_steps=2000, seeds="1", workers="1")
    rows = read_rows(tmp_path / "compare.csv")
    assert [row["agent"] for row in rows] == ["noise", "ppo"]
    ppo = rows[1]
    assert 0 < int(ppo["env_steps"]) <= 2000 and int(ppo["episodes"]) >= 2
    assert "| PPO (Stable-Baselines3)" in (tmp_path / "compare.md").read_text()


def test_compare_takes_any_task(tmp_path, capsys):
    import json

    stdout = run_compare(tmp_path, "chaotic", env_steps=120, seeds="1",
                         flags=["--task", "rooms", "--task-option", "time_limit_steps=40"])
    saved = json.loads((tmp_path / "runs" / "chaotic-seed0" / "config.json").read_text())
    assert saved["run"]["task"] == "rooms"
    assert [fact[0] for fact in saved["episode_facts"]][:2] == ["pressed", "passed"]
    assert stdout.count("# rooms: 120 environment steps per run") == 1 and "--task rooms" in stdout
    assert main(["compare", "--task", "no_such_task", "--agents", "chaotic",
                 "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown task 'no_such_task'" in err[0]


def test_a_baselines_episodes_record_the_task_facts_as_a_run_does():
    """EpisodeEnds counts a counted fact over an episode's steps and keeps the others' value
    after the last step, each episode afresh: the numbers a run's metrics.csv holds."""
    import gymnasium

    from chaos_mj import tasks
    from chaos_mj.training import RunConfig, make_env

    facts = tuple(fact for fact in make_env(RunConfig(task="rooms")).task.EPISODE_FACTS
                  if not fact.success)
    assert [fact.column for fact in facts] == ["pressed", "passed", "wall_steps"]
    env = gymnasium.make(tasks.GYM_ENV_ID, task="rooms", seed=3, time_limit_steps=80)
    log = compare_module.EpisodeEnds(env, facts)
    expected = []
    for action in ([0.5, 0.5], [0.5, 0.3]):  # straight into a wall, then a wide circle
        log.reset()
        wall_steps, done = 0, False
        while not done:
            _, _, terminated, truncated, info = log.step(np.array(action))
            wall_steps += info["step_facts"]["wall_steps"]
            done = terminated or truncated
        expected.append({"pressed": int(info["step_facts"]["pressed"]),
                         "passed": int(info["step_facts"]["passed"]), "wall_steps": wall_steps})
    assert log.facts == expected
    assert expected[0]["wall_steps"] > 0  # the straight drive met a wall


@pytest.mark.parametrize("agents", ["chaotic,noise", "chaotic,ppo"])
def test_compare_reports_the_task_facts_of_every_learner(tmp_path, agents):
    if "ppo" in agents:
        pytest.importorskip("stable_baselines3")
    stdout = run_compare(tmp_path, agents, env_steps=400, seeds="1", workers="1",
                         flags=["--task", "rooms", "--task-option", "time_limit_steps=100"])
    names = agents.split(",")
    for agent in names:
        episodes = read_rows(tmp_path / "runs" / f"{agent}-seed0" / "episodes.csv")
        assert list(episodes[0])[4:] == ["pressed", "passed", "wall_steps"] and len(episodes) == 4
    chaotic_metrics = read_rows(tmp_path / "runs" / "chaotic-seed0" / "metrics.csv")
    chaotic_episodes = read_rows(tmp_path / "runs" / "chaotic-seed0" / "episodes.csv")
    for column in ("pressed", "passed", "wall_steps"):  # as metrics.csv has them (bools as 0/1)
        assert ([int(row[column] in ("1", "True")) if column != "wall_steps" else row[column]
                 for row in chaotic_metrics]
                == [int(row[column]) if column != "wall_steps" else row[column]
                    for row in chaotic_episodes])
    rows = read_rows(tmp_path / "compare.csv")
    for row in rows:
        episodes = read_rows(tmp_path / "runs" / f"{row['agent']}-seed0" / "episodes.csv")
        assert float(row["wall_steps_last100"]) == pytest.approx(
            np.mean([int(e["wall_steps"]) for e in episodes]))
    assert "| button pressed (share, last 100) | through door (share, last 100) |" in stdout
