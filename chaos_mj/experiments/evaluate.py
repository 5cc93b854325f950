"""Does every seed learn, and how chaotic does it stay? A sweep's or a run's checkpoints,
scored (`chaos-mj evaluate`).

    chaos-mj evaluate DIR [DIR ...] [--layouts 200] [--lyapunov-every 0] [--episodes N]
                      [--workers 2] [--json FILE]

DIR is a `chaos-mj sweep` output (its runs, DIR/runs/<configuration>/seed<N>) or one run
directory. For every run, on its first `episodes` rows (or the first --episodes N, with the
checkpoint of episode N, so that runs of different lengths compare at the same point):

- episodes and env steps to a 100-episode success of 0.9 (`sweep.stats.episodes_to_success`);
- mean steps over the last 500 episodes (time-outs count their 1000 steps);
- the last checkpoint's policy frozen (learn=False) on `--layouts` fresh random layouts
  (`analysis.frozen`: the same layouts for every run);
- with --lyapunov-every K > 0: the one-step exponent (the paper's measure) and the largest
  (Benettin) exponent of the checkpoints at episodes 0, K, 2K, ... and the last
  (`analysis.closed_loop.measure_lyapunov`, on copies), so "stays > 0 throughout learning"
  can be read off: its lowest value over those checkpoints.

Per configuration the table counts the seeds meeting each target of a learned seed (0.9
within the run, last-500 mean steps <= 200, frozen success >= 0.95, or another frozen target:
`table(rows, frozen_target=0.9)`, ``--frozen-target 0.9``) and gives every seed's numbers:
all seeds, none left out.
"""

from __future__ import annotations

import json
import multiprocessing
from pathlib import Path

import numpy as np

from chaos_mj.errors import UserError

LAST = 500
"""Episodes of the final mean steps."""
STEPS_TARGET = 200
"""Last-500 mean steps of a seed that has learned."""
FROZEN_TARGET = 0.95
"""Frozen success of a seed that has learned."""


def evaluate_run(run_dir, layouts: int = 200, lyapunov_every: int = 0,
                 episodes: int | None = None) -> dict:
    """The numbers of one run directory (see the module docstring), cut at its first
    `episodes` episodes (None: the run's own length), which must be one of its checkpoints."""
    from chaos_mj.analysis.closed_loop import measure_lyapunov
    from chaos_mj.analysis.frozen import frozen_score
    from chaos_mj.experiments.sweep.stats import episodes_to_success, final_stats
    from chaos_mj.training import checkpoints, load_agent, make_env, read_metrics, read_run_config
    from chaos_mj.training.run_dir import RunDirectory

    run_dir = Path(run_dir)
    config = read_run_config(run_dir)
    cut = config.episodes if episodes is None else min(episodes, config.episodes)
    rows = read_metrics(run_dir)[:cut]
    success = RunDirectory(run_dir).success_column()  # the task's success fact
    saved = [e for e in checkpoints.episodes_saved(run_dir / "checkpoints") if e <= cut]
    if not saved or saved[-1] != len(rows):
        raise UserError(f"{run_dir} has no checkpoint at episode {len(rows)}: pick --episodes "
                        "at one of its checkpoints (a finished run's length, or a multiple of "
                        "its checkpoint_every)")
    last = checkpoints.path_of(run_dir / "checkpoints", saved[-1])
    milestone = episodes_to_success(rows, success)
    last_success, last_steps = final_stats(rows, success, LAST)
    # a sweep's run is OUT/runs/<configuration>/seed<N>; a lone run is its own configuration
    in_sweep = run_dir.name == f"seed{config.seed}"
    row = {"run": str(run_dir), "configuration": run_dir.parent.name if in_sweep else run_dir.name,
           "seed": config.seed, "episodes": len(rows),
           "agent_options": config.agent_options, "task_options": config.task_options,
           "to_0.9": milestone.episode if milestone else None,
           "env_steps_to_0.9": milestone.env_steps if milestone else None,
           "last_steps": last_steps, "last_success": last_success,
           "frozen": frozen_score(last, layouts).success}
    if lyapunov_every > 0:
        picks = sorted({e for e in saved if e % lyapunov_every == 0} | {saved[-1]})
        env = make_env(config)
        exponents = []
        for episode in picks:
            agent = load_agent(checkpoints.path_of(run_dir / "checkpoints", episode)).agent
            result = measure_lyapunov(agent, env)
            exponents.append((episode, result.closed_loop, result.benettin))
        row["lyapunov"] = exponents
    return row


def run_dirs(path) -> list[Path]:
    """`path` itself if it is a run directory (holding config.json), else every run
    directory of the sweep output `path` (path/runs/<configuration>/<seed>), sorted."""
    path = Path(path)
    if (path / "config.json").is_file():
        return [path]
    dirs = sorted(p.parent for p in (path / "runs").glob("*/*/config.json"))
    if not dirs:
        raise UserError(f"no runs under {path / 'runs'} (a `chaos-mj sweep` output) and no "
                        f"run directory at {path}")
    return dirs


def evaluate_runs(paths, layouts: int = 200, lyapunov_every: int = 0,
                  episodes: int | None = None, workers: int = 2) -> list[dict]:
    """`evaluate_run` of every run directory of `paths` (sweep outputs or run directories,
    `run_dirs`), `workers` runs at a time in spawned processes (one: in this process).
    Bad arguments and a run without a checkpoint at `episodes` raise UserError."""
    if (layouts < 1 or workers < 1 or lyapunov_every < 0
            or (episodes is not None and episodes < 1)):
        raise UserError("--layouts, --workers and --episodes must be positive, "
                        "--lyapunov-every >= 0")
    jobs = [(str(d), layouts, lyapunov_every, episodes) for path in paths for d in run_dirs(path)]
    if workers == 1:
        return [evaluate_run(*job) for job in jobs]
    with multiprocessing.get_context("spawn").Pool(min(workers, len(jobs))) as pool:
        return pool.starmap(evaluate_run, jobs, chunksize=1)


def table(rows: list[dict], frozen_target: float = FROZEN_TARGET) -> str:
    """Markdown: per configuration, a line per seed and the counts (frozen success counted
    against `frozen_target`)."""
    lines = []
    by_config: dict[str, list[dict]] = {}
    for row in rows:
        by_config.setdefault(row["configuration"], []).append(row)
    for name, group in by_config.items():
        group.sort(key=lambda r: r["seed"])
        lyapunov = "lyapunov" in group[0]
        options = json.dumps(group[0]["agent_options"])
        if group[0].get("task_options"):
            options += f", task options {json.dumps(group[0]['task_options'])}"
        lines += ["", f"### {name} (overrides {options})", "",
                  "| seed | episodes to 0.9 | env steps to 0.9 | last-500 success | last-500 "
                  "mean steps | frozen success |"
                  + (" one-step exponent: first / lowest / last | largest exponent: last |"
                     if lyapunov else ""),
                  "|---|---|---|---|---|---|" + ("---|---|" if lyapunov else "")]
        for r in group:
            line = (f"| {r['seed']} | {r['to_0.9'] or 'never'} | {r['env_steps_to_0.9'] or '-'} "
                    f"| {r['last_success']:.2f} | {r['last_steps']:.0f} | {r['frozen']:.3f} |")
            if lyapunov:
                one_step = [e[1] for e in r["lyapunov"]]
                line += (f" {one_step[0]:+.3f} / {min(one_step):+.3f} / {one_step[-1]:+.3f} | "
                         f"{r['lyapunov'][-1][2]:+.3f} |")
            lines.append(line)
        n = len(group)
        reached = sum(r["to_0.9"] is not None for r in group)
        short = sum(r["last_steps"] <= STEPS_TARGET for r in group)
        frozen = sum(r["frozen"] >= frozen_target for r in group)
        steps = [r["env_steps_to_0.9"] for r in group if r["env_steps_to_0.9"]]
        lines += ["", f"- reached 0.9: {reached} of {n}; last-{LAST} mean steps <= "
                      f"{STEPS_TARGET}: {short} of {n}; frozen success >= {frozen_target:g}: "
                      f"{frozen} of {n}; env steps to 0.9, median of those that got there: "
                      f"{int(np.median(steps)) if steps else '-'}"]
    return "\n".join(lines)
