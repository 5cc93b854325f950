"""Behaviour is pinned: a short run's metrics equal, byte for byte, the first rows of runs
recorded before the package was restructured (tests/data, written by the previous layout's
`chaos-mj train --episodes 300 --seed 0` and `chaos-mj train --agent noise --episodes 100
--seed 1`)."""

from pathlib import Path

import pytest

from chaos_mj.cli import main

DATA = Path(__file__).parent / "data"
CASES = [("chaotic", 0, 40, "reference_chaotic_seed0_300ep.csv"),
         ("noise", 1, 25, "reference_noise_seed1_100ep.csv")]


@pytest.mark.parametrize("agent, seed, episodes, reference", CASES)
def test_short_run_repeats_the_recorded_metrics(tmp_path, agent, seed, episodes, reference):
    run_dir = tmp_path / "run"
    assert main(["train", "--quiet", "--agent", agent, "--seed", str(seed), "--episodes",
                 str(episodes), "--run-dir", str(run_dir)]) == 0
    got = (run_dir / "metrics.csv").read_text().splitlines()
    want = (DATA / reference).read_text().splitlines()[:episodes + 1]
    assert got[0] == want[0]  # the same columns, in the same order
    for line, (new, old) in enumerate(zip(got, want)):
        assert new == old, f"{reference} row {line} differs"
    assert len(got) == len(want)
