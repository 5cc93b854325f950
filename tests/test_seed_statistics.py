"""Verdicts over seeds (t intervals), frozen scores on fresh layouts, and the learning check
of a sweep's runs."""

import json
import math

import numpy as np
import pytest
from scipy import stats

from chaos_mj.analysis.frozen import frozen_score
from chaos_mj.analysis.over_seeds import over_seeds
from chaos_mj.experiments import learning_check
from chaos_mj.training import RunConfig, train

SHORT = {"time_limit_steps": 60}


# ---------------------------------------------------------------------------- over seeds

def test_the_interval_is_students_t_over_the_seeds():
    values = [0.012, 0.009, 0.016, -0.001, 0.011]
    result = over_seeds(values, ">")
    d = np.array(values)
    half = stats.t.ppf(0.975, 4) * d.std(ddof=1) / math.sqrt(5)
    assert result.mean == pytest.approx(d.mean())
    assert (result.low, result.high) == pytest.approx((d.mean() - half, d.mean() + half))
    # one seed below 0 but the mean's interval above it: holds over the seeds
    assert result.low > 0 and result.holds and result.verdict == "holds"


def test_scatter_that_straddles_the_threshold_is_not_shown():
    # The earlier reproduction's exponent rise: positive on average, inside the scatter.
    result = over_seeds([0.012, -0.010, 0.004, 0.009, -0.006], ">")
    assert result.mean > 0 and result.low < 0 and result.holds is False
    assert result.verdict == "not shown"
    below = over_seeds([0.30, 0.40, 0.35], "<", 0.5)
    assert below.holds and "< 0.5" in below.text()
    assert over_seeds([0.3, 0.9], "<", 0.5).holds is False


def test_one_seed_gives_no_verdict_and_nan_is_dropped():
    assert over_seeds([0.5], ">").holds is None
    assert over_seeds([0.5, float("nan")], ">").verdict == "no verdict (one seed)"
    with pytest.raises(ValueError):
        over_seeds([1, 2], ">=")


# ---------------------------------------------------------------------------- frozen scores

@pytest.fixture(scope="module")
def run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("check") / "runs" / "tiny" / "seed0"
    train(RunConfig(task_options=SHORT, episodes=4, checkpoint_every=2, seed=0), run_dir,
          progress=False)
    return run_dir


def test_a_frozen_score_is_repeatable_and_does_not_touch_the_run(run):
    before = {p.name: p.read_bytes() for p in (run / "checkpoints").iterdir()}
    first, again = frozen_score(run, 3), frozen_score(run, 3)
    assert first == again and first.layouts == 3 and first.episode == 4
    assert 0.0 <= first.success <= 1.0 and 1 <= first.mean_steps <= 60
    assert {p.name: p.read_bytes() for p in (run / "checkpoints").iterdir()} == before
    # other task options act on other physics: the flipped sensors change the rollouts
    flipped = frozen_score(run, 3, {"mirror_sensors": True, "rotate_sensors": 180.0})
    assert flipped.layouts == 3 and flipped != first or flipped.mean_steps == 60


def test_the_learning_check_reads_every_run_with_its_exponents(run, capsys):
    sweep_out = run.parent.parent.parent
    out = sweep_out / "check.json"
    assert learning_check.main([str(sweep_out), "--layouts", "2", "--lyapunov-every", "2",
                                "--workers", "1", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "### tiny" in printed and "| 0 | never |" in printed
    # a run's task options are named with its config: they change the task it learned
    assert 'task options {"time_limit_steps": 60}' in printed
    assert "frozen success >= 0.95: 0 of 1" in printed or "frozen success >= 0.95: 1 of 1" in printed
    row = json.loads(out.read_text())[0]
    assert [e[0] for e in row["lyapunov"]] == [0, 2, 4]
    assert all(math.isfinite(e[1]) and math.isfinite(e[2]) for e in row["lyapunov"])
    assert row["last_steps"] == pytest.approx(
        np.mean([int(line.split(",")[1]) for line in
                 (run / "metrics.csv").read_text().splitlines()[1:]]))


def test_the_learning_check_cuts_runs_at_a_checkpoint(run, capsys):
    sweep_out = run.parent.parent.parent
    out = sweep_out / "cut.json"
    assert learning_check.main([str(sweep_out), "--layouts", "1", "--episodes", "2",
                                "--workers", "1", "--json", str(out)]) == 0
    row = json.loads(out.read_text())[0]
    steps = [int(line.split(",")[1]) for line in (run / "metrics.csv").read_text().splitlines()[1:]]
    assert row["episodes"] == 2 and row["last_steps"] == pytest.approx(np.mean(steps[:2]))
    assert learning_check.main([str(sweep_out), "--episodes", "3", "--workers", "1"]) == 2
    assert "no checkpoint at episode 3" in capsys.readouterr().err


def test_the_learning_check_names_a_folder_without_runs(tmp_path, capsys):
    assert learning_check.main([str(tmp_path)]) == 2
    assert "no runs under" in capsys.readouterr().err
