"""``chaos-mj states RUN``: the actor's internal state at an event, before and after learning
(`chaos_mj.analysis.states`), as a figure and a table of the run.

    chaos-mj states runs/rooms-chaotic-default-...-seed0 --episodes 20
    chaos-mj states RUN --event passed --out figures/
    chaos-mj states RUN/checkpoints/ep000250.npz     # an earlier checkpoint of the run

The run's latest checkpoint (or the checkpoint file given) and its untrained learner (the same seed's initial weights) each
act frozen for ``episodes`` episodes from the same starts (the frozen scores' fresh-layout
seed). Writes to OUT (default: the run's directory, that of a checkpoint file too): states.png (the states' 2-D PCA
projection coloured by phase, untrained and trained side by side), states.md and states.csv
(`StateSummary` per learner).
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np

from chaos_mj.analysis import states
from chaos_mj.analysis.frozen import FRESH_LAYOUT_SEED
from chaos_mj.errors import UserError
from chaos_mj.training import load_agent, make_agent, make_env

FIGURE, TABLE, CSV = "states.png", "states.md", "states.csv"


def analyse_run(run_dir, episodes: int = 20, event: str | None = None, out=None,
                seed: int = FRESH_LAYOUT_SEED, allow_changed_model: bool = False) -> str:
    """Record, summarise and draw; returns the markdown table (also written to OUT).
    `run_dir` is a run directory (its latest checkpoint) or one of its checkpoint files."""
    if episodes < 1:
        raise UserError(f"--episodes must be at least 1, got {episodes}")
    loaded = load_agent(run_dir, allow_changed_model)
    env = make_env(loaded.run_config)
    column = states.event_column(env.task, event)
    fact = env.task.EPISODE_FACTS[column]
    learners = [("untrained", make_agent(loaded.run_config, env)),
                (f"trained (episode {loaded.episode})", loaded.agent)]
    names = states.phase_names(env.task)
    rows, panels = [], []
    for name, agent in learners:
        recording = states.record(env, agent, episodes, seed)
        rows.append(states.summarize(name, env, agent, recording, column))
        panels.append((name, recording, states.event_steps(recording, column)))
    out = Path(out) if out is not None else run_directory(run_dir)
    out.mkdir(parents=True, exist_ok=True)
    draw(out / FIGURE, panels, env.task, names, fact.label)
    write_csv(out / CSV, rows)
    text = table(rows, fact.label, loaded.run_config.task, episodes)
    (out / TABLE).write_text(text)
    return text


def run_directory(path) -> Path:
    """The run directory of a run directory or of a checkpoint file (RUN/checkpoints/*.npz)."""
    path = Path(path)
    return path.parent.parent if path.is_file() else path


def _number(value: float, digits: int = 3) -> str:
    return "—" if value is None or (isinstance(value, float) and math.isnan(value)) \
        else f"{value:.{digits}f}"


def table(rows, event_label: str, task: str, episodes: int) -> str:
    header = ("learner", "steps", f"events ({event_label})", "‖du‖/‖ds‖ at event",
              "‖du‖/‖ds‖ ordinary (median)", "event / ordinary", "‖du‖ event / ordinary",
              "‖ds‖ event / ordinary", "LE before event", "LE after event")
    lines = [f"# The internal state at '{event_label}' ({task}, {episodes} frozen episodes "
             "each)", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        cells = (row.learner, row.steps, row.events, _number(row.gain_at_event),
                 _number(row.gain_ordinary), _number(row.event_over_ordinary, 2),
                 f"{_number(row.du_at_event)} / {_number(row.du_ordinary)}",
                 f"{_number(row.ds_at_event)} / {_number(row.ds_ordinary)}",
                 _number(row.le_before_event), _number(row.le_after_event))
        lines.append("| " + " | ".join(str(cell) for cell in cells) + " |")
    lines += ["", "‖du‖/‖ds‖: the internal state's change over the input's, at the steps the "
              "event fact turns on and (median) at the other steps; LE: the closed-loop "
              "one-step exponent at steps before each episode's first event and after it "
              "(— where there is none)."]
    return "\n".join(lines) + "\n"


def write_csv(path: Path, rows) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=[field.name for field in
                                               dataclasses.fields(states.StateSummary)])
        writer.writeheader()
        for row in rows:
            writer.writerow(dataclasses.asdict(row))


def draw(path: Path, panels, task, names, event_label: str) -> None:
    """One panel per learner: its states on their first two principal axes, coloured by
    phase, the event steps ringed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.6), squeeze=False)
    colours = plt.get_cmap("viridis")(np.linspace(0, 0.9, len(names)))
    for ax, (name, recording, events) in zip(axes[0], panels):
        projected, variance = states.principal_components(recording.states)
        phase = states.phase_of(task, recording.facts)
        for index, label in enumerate(names):
            chosen = phase == index
            if chosen.any():
                ax.scatter(*projected[chosen].T, s=4, color=colours[index], alpha=0.6,
                           label=f"{label} ({chosen.sum()})")
        if len(events):
            ax.scatter(*projected[events].T, s=60, facecolors="none", edgecolors="red",
                       linewidths=1.2, label=f"{event_label}: the step it turns on")
        ax.set_title(name)
        ax.set_xlabel(f"PC 1 ({variance[0]:.0%} of variance)")
        ax.set_ylabel(f"PC 2 ({variance[1]:.0%})")
        ax.legend(fontsize=7, markerscale=2, loc="best")
    figure.suptitle("The actor's internal state u, 2-D PCA, coloured by phase")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
