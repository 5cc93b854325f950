"""Does every seed learn, and how chaotic does it stay? The checks of a finished sweep.

    python scripts/learning_check.py SWEEP_OUT [SWEEP_OUT ...] [--layouts 200] [--lyapunov-every 0]
                                     [--episodes N] [--workers 2] [--json FILE]

For every run of a `chaos-mj sweep` output (SWEEP_OUT/runs/<configuration>/seed<N>), on
its first `episodes` rows (or the first --episodes N, with the checkpoint of episode N, so
that runs of different lengths compare at the same point):

- episodes and env steps to a 100-episode success of 0.9 (`sweep.stats.episodes_to_success`);
- mean steps over the last 500 episodes (time-outs count their 1000 steps);
- the last checkpoint's policy frozen (learn=False) on `--layouts` fresh random layouts
  (`analysis.frozen`: the same layouts for every run);
- with --lyapunov-every K > 0: the one-step exponent (the paper's measure) and the largest
  (Benettin) exponent of the checkpoints at episodes 0, K, 2K, ... and the last
  (`analysis.closed_loop.measure_lyapunov`, on copies), so "stays > 0 throughout learning"
  can be read off: its lowest value over those checkpoints.

Per configuration the table counts the seeds meeting each target of issue 15 (0.9 within
the run, last-500 mean steps <= 200, frozen success >= 0.95) and gives every seed's numbers:
all seeds, none left out.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
from pathlib import Path

import numpy as np

from chaos_mj.errors import UserError

LAST = 500
"""Episodes of the final mean steps."""
STEPS_TARGET = 200
"""Last-500 mean steps of a seed that has learned (issue 15)."""
FROZEN_TARGET = 0.95
"""Frozen success of a seed that has learned (issue 15)."""


def check_run(job: tuple[str, int, int, int | None]) -> dict:
    """The numbers of one run directory (see the module docstring)."""
    from chaos_mj.analysis.closed_loop import measure_lyapunov
    from chaos_mj.analysis.frozen import frozen_score
    from chaos_mj.experiments.sweep.stats import episodes_to_success, final_stats
    from chaos_mj.training import checkpoints, load_agent, make_env, read_metrics, read_run_config
    from chaos_mj.training.run_dir import RunDirectory

    run_dir, layouts, lyapunov_every, cut = Path(job[0]), job[1], job[2], job[3]
    config = read_run_config(run_dir)
    episodes = config.episodes if cut is None else min(cut, config.episodes)
    rows = read_metrics(run_dir)[:episodes]
    success = RunDirectory(run_dir).success_column()  # the task's success fact
    saved = [e for e in checkpoints.episodes_saved(run_dir / "checkpoints") if e <= episodes]
    if not saved or saved[-1] != len(rows):
        raise UserError(f"{run_dir} has no checkpoint at episode {len(rows)}: pick --episodes "
                        "at one of its checkpoints (a finished run's length, or a multiple of "
                        "its checkpoint_every)")
    last = checkpoints.path_of(run_dir / "checkpoints", saved[-1])
    milestone = episodes_to_success(rows, success)
    last_success, last_steps = final_stats(rows, success, LAST)
    row = {"run": str(run_dir), "seed": config.seed, "episodes": len(rows),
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


def run_dirs(sweep_out: Path) -> list[Path]:
    """Every run directory (holding config.json) under SWEEP_OUT/runs, sorted."""
    dirs = sorted(p.parent for p in (sweep_out / "runs").glob("*/*/config.json"))
    if not dirs:
        raise UserError(f"no runs under {sweep_out / 'runs'} (a `chaos-mj sweep` output)")
    return dirs


def table(rows: list[dict]) -> str:
    """Markdown: per configuration, a line per seed and the counts."""
    lines = []
    by_config: dict[str, list[dict]] = {}
    for row in rows:
        by_config.setdefault(Path(row["run"]).parent.name, []).append(row)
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
        frozen = sum(r["frozen"] >= FROZEN_TARGET for r in group)
        steps = [r["env_steps_to_0.9"] for r in group if r["env_steps_to_0.9"]]
        lines += ["", f"- reached 0.9: {reached} of {n}; last-{LAST} mean steps <= "
                      f"{STEPS_TARGET}: {short} of {n}; frozen success >= {FROZEN_TARGET}: "
                      f"{frozen} of {n}; env steps to 0.9, median of those that got there: "
                      f"{int(np.median(steps)) if steps else '-'}"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_out", type=Path, nargs="+")
    parser.add_argument("--layouts", type=int, default=200)
    parser.add_argument("--lyapunov-every", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=None,
                        help="cut every run to its first N episodes (a checkpoint of each)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", type=Path, help="also write every run's numbers here")
    args = parser.parse_args(argv)
    if (args.layouts < 1 or args.workers < 1 or args.lyapunov_every < 0
            or (args.episodes is not None and args.episodes < 1)):
        parser.error("--layouts, --workers and --episodes must be positive, "
                     "--lyapunov-every >= 0")
    try:
        jobs = [(str(d), args.layouts, args.lyapunov_every, args.episodes)
                for out in args.sweep_out for d in run_dirs(out)]
        with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
            rows = pool.map(check_run, jobs, chunksize=1)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    print(table(rows))
    return 0
