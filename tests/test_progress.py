"""Progress reports: `reproduce`'s per-seed, per-phase lines (and that they change no metric),
`render`'s tqdm bar (on the file asked for, off when not a terminal or with --quiet)."""

from __future__ import annotations

import io
import re

import numpy as np

from chaos_mj.viz import video as render  # sets MUJOCO_GL before mujoco is imported
from chaos_mj.cli import main
from chaos_mj.training.progress import Progress
from chaos_mj.training import RunConfig, read_metrics, train

TINY = dict(task_options={"time_limit_steps": 60}, episodes=5, seed=0, checkpoint_every=5)
LINE = re.compile(r"^seed 0 learn: (\d+)/5 episodes, success (\d\.\d\d) \(last (\d+)\), "
                  r"(ETA|took) (\d+ s|\d+\.\d min)$")


def test_progress_lines_report_episodes_success_and_eta_without_changing_metrics(tmp_path):
    stream = io.StringIO()
    config = RunConfig(**TINY).validate()
    train(config, tmp_path / "with", progress=False,
          hooks=(Progress("seed 0 learn", 5, every=2, stream=stream),))
    train(config, tmp_path / "without", progress=False)
    assert ((tmp_path / "with" / "metrics.csv").read_bytes()
            == (tmp_path / "without" / "metrics.csv").read_bytes())

    lines = stream.getvalue().splitlines()
    matches = [LINE.match(line) for line in lines]
    assert all(matches), lines
    assert [int(m[1]) for m in matches] == [2, 4, 5]  # every 2 episodes and the last
    assert [m[4] for m in matches] == ["ETA", "ETA", "took"]
    # The success rate since the previous line is the metrics' own.
    reached = [row["reached"] for row in read_metrics(tmp_path / "with")]
    for m, (lo, hi) in zip(matches, [(0, 2), (2, 4), (4, 5)]):
        assert int(m[3]) == hi - lo
        assert float(m[2]) == round(sum(reached[lo:hi]) / (hi - lo), 2)


def test_progress_prints_a_tenth_at_a_time_by_default():
    assert Progress("x", 3000).every == 300 and Progress("x", 6).every == 1


class _Stub:
    last_td = last_output_change = 0.0

    def begin_episode(self, obs):
        return np.array([0.3, 0.3])

    def observe(self, reward, obs, discount, last, learn=True):
        return None if last else np.array([0.3, 0.3])


def test_render_progress_bar_counts_control_steps(tmp_path, capsys):
    layout = render.chosen_layout("reach_avoid", {}, [0.0, -4.0, 80.0, 5.0, 2.0])
    options = render.VideoOptions(width=160, height=120, cameras=("top",), every=3,
                                  max_steps=6, hold_seconds=0)
    bar = io.StringIO()
    render.render_episodes([render.Subject("stub", _Stub())], [layout, layout],
                           tmp_path / "v.mp4", options, progress=bar)
    text = bar.getvalue()
    assert "rendering" in text and "12/12" in text  # 2 episodes x 6 steps
    assert "episode 2/2" in text

    render.render_episodes([render.Subject("stub", _Stub())], [layout], tmp_path / "w.mp4",
                           options)  # progress off by default
    assert capsys.readouterr().err == ""


def test_render_cli_quiet_and_not_a_terminal_show_no_bar(tmp_path, capsys):
    base = ["render", "--untrained", "--episodes", "1", "--max-steps", "4", "--size",
            "160x120", "--camera", "top", "--hold", "0"]
    for extra in ([], ["--quiet"]):  # pytest's captured stderr is not a terminal
        assert main([*base, "--output", str(tmp_path / f"v{len(extra)}.mp4"), *extra]) == 0
        out, err = capsys.readouterr()
        assert "episode 1/1  untrained" in out and "frames/s" in out  # per-episode lines kept
        assert "rendering" not in err and "step/s" not in err
