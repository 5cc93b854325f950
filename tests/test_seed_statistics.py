"""Verdicts over seeds (t intervals), frozen scores on fresh layouts, and `chaos-mj evaluate`
of a sweep's runs or of one run."""

import json
import math

import numpy as np
import pytest
from scipy import stats

from chaos_mj.analysis.frozen import frozen_score
from chaos_mj.analysis.over_seeds import over_seeds
from chaos_mj.cli import main
from chaos_mj.experiments.evaluate import evaluate_runs, table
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


def test_evaluate_reads_every_run_with_its_exponents(run, capsys):
    sweep_out = run.parent.parent.parent
    out = sweep_out / "check.json"
    assert main(["evaluate", str(sweep_out), "--layouts", "2", "--lyapunov-every", "2",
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


def test_evaluate_cuts_runs_at_a_checkpoint(run, capsys):
    sweep_out = run.parent.parent.parent
    out = sweep_out / "cut.json"
    assert main(["evaluate", str(sweep_out), "--layouts", "1", "--episodes", "2",
                 "--workers", "1", "--json", str(out)]) == 0
    row = json.loads(out.read_text())[0]
    steps = [int(line.split(",")[1]) for line in (run / "metrics.csv").read_text().splitlines()[1:]]
    assert row["episodes"] == 2 and row["last_steps"] == pytest.approx(np.mean(steps[:2]))
    assert main(["evaluate", str(sweep_out), "--episodes", "3", "--workers", "1"]) == 2
    assert one_error_line(capsys, "no checkpoint at episode 3")


def one_error_line(capsys, message) -> bool:
    err = capsys.readouterr().err.strip().splitlines()
    return len(err) == 1 and err[0].startswith("chaos-mj: error: ") and message in err[0]


def test_evaluate_names_a_folder_without_runs(tmp_path, capsys):
    assert main(["evaluate", str(tmp_path)]) == 2
    assert one_error_line(capsys, "no runs under")


@pytest.mark.parametrize("flags, message", [
    (["--layouts", "0"], "must be positive"), (["--workers", "0"], "must be positive"),
    (["--episodes", "0"], "must be positive"), (["--lyapunov-every", "-1"], ">= 0"),
])
def test_bad_evaluate_flags_are_one_error_line(run, capsys, flags, message):
    assert main(["evaluate", str(run), *flags]) == 2
    assert one_error_line(capsys, message)


def test_evaluate_needs_a_directory_and_whole_numbers(capsys):
    for argv in (["evaluate"], ["evaluate", "somewhere", "--layouts", "many"]):
        with pytest.raises(SystemExit) as stop:
            main(argv)
        err = capsys.readouterr().err.strip().splitlines()
        assert stop.value.code == 2 and len(err) == 1
        assert err[0].startswith("chaos-mj: error: evaluate: ")  # the one prefix


def test_evaluate_takes_a_run_directory_and_workers_score_as_one_process(run, tmp_path):
    """A run directory given alone is its own configuration; spawned workers score exactly
    as this process does."""
    import shutil

    lone = tmp_path / "my-run"
    shutil.copytree(run, lone)
    sweep_out = run.parent.parent.parent
    [alone] = evaluate_runs([lone], layouts=2, workers=1)
    [in_sweep] = evaluate_runs([sweep_out], layouts=2, workers=1)
    assert (alone["configuration"], alone["run"]) == ("my-run", str(lone))
    assert in_sweep["configuration"] == "tiny"
    assert {**alone, "run": in_sweep["run"], "configuration": "tiny"} == in_sweep
    assert evaluate_runs([lone, sweep_out], layouts=2, workers=2) == [alone, in_sweep]
    assert "### my-run" in table([alone]) and "| 0 | never |" in table([alone])


def test_the_frozen_target_of_the_counts_is_a_choice(capsys, tmp_path):
    """The variants' table counts seeds at a frozen success of 0.9, the ten-seed one at 0.95."""
    from chaos_mj.experiments.evaluate import table

    rows = [{"configuration": "pair", "seed": seed, "agent_options": {}, "task_options": {},
             "to_0.9": 100, "env_steps_to_0.9": 5000, "last_success": 0.95, "last_steps": 150,
             "frozen": frozen} for seed, frozen in enumerate((0.99, 0.93, 0.91, 0.40))]
    assert "frozen success >= 0.95: 1 of 4" in table(rows)
    assert "frozen success >= 0.9: 3 of 4" in table(rows, frozen_target=0.9)
    assert main(["evaluate", str(tmp_path), "--frozen-target", "1.5"]) == 2
    assert one_error_line(capsys, "--frozen-target must be within [0, 1], got 1.5")


def test_the_frozen_failures_study_lists_what_evaluate_counts(run):
    """scripts/studies/frozen_failures.py replays evaluate's frozen layouts: its misses are
    1 - the frozen success, each with where it started and ended."""
    from conftest import load_study

    study = load_study("frozen_failures")
    missed = study.failures(run, 4)
    assert len(missed) == round(4 * (1 - frozen_score(run, 4).success))
    for row in missed:
        assert row["steps"] == 60 and max(map(abs, row["end"])) < 10 and row["ground"] >= 0
    # --driver drives each missed layout on an env of its own: the frozen rollouts are untouched
    driven = study.failures(run, 4, driver=True)
    assert [{k: v for k, v in row.items() if k != "driver_reached"} for row in driven] == missed
    assert all(isinstance(row["driver_reached"], bool) for row in driven)
