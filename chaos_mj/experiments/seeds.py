"""Does the learner learn? Train several seeds in parallel and print a per-seed table.

    python scripts/learning_seeds.py [--seeds 0 1 2 3 4] [--episodes 5000] [--preset default]
                                     [--set FIELD=VALUE ...] [--task-option NAME=VALUE ...]
                                     [--runs-root runs/seeds] [--workers 2] [--window N]

Target (issue 3): with the default config at least 4 of 5 seeds reach a 100-episode success
rate >= 0.9 within 5,000 episodes, and the last 100 episodes' mean steps is <= 250.
Each seed is a normal run directory (resumable, plottable); existing runs are resumed (their
wall time sums the sessions, a killed one up to its last checkpoint), so running it
again on finished runs only reprints the table. --window N adds the success rate and mean
steps over the last N episodes (steadier than the last 100 when comparing settings).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing

import numpy as np

from chaos_mj.training.config import parse_assignments
from chaos_mj.training import RunConfig, default_run_dir, train


def first_success(reached: np.ndarray, level: float = 0.9, window: int = 100):
    """First episode at which the trailing 100-episode success rate reaches ``level``."""
    if len(reached) < window:
        return None
    rates = np.convolve(reached, np.ones(window) / window, mode="valid")
    hits = np.nonzero(rates >= level - 1e-12)[0]
    return int(hits[0] + window) if len(hits) else None


def run_seed(job):
    config, root = job
    run_dir = default_run_dir(config, root)
    try:
        result = train(config, run_dir, progress=False)
    except Exception as exc:  # report the seed, keep the others going
        if "already holds results" not in str(exc):
            return config.seed, None, f"{type(exc).__name__}: {exc}", 0.0
        result = train(None, run_dir, resume=True, progress=False, episodes=config.episodes)
    sessions = json.loads((run_dir / "timing.json").read_text())["sessions"]
    return config.seed, result.metrics, None, sum(s["wall_seconds"] for s in sessions)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--episodes", type=int, default=5000)
    parser.add_argument("--agent", default="chaotic")
    parser.add_argument("--preset", default="default")
    parser.add_argument("--set", dest="agent_options", action="append", default=[])
    parser.add_argument("--task-option", dest="task_options", action="append", default=[])
    parser.add_argument("--runs-root", default="runs/seeds")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--window", type=int, default=None,
                        help="also print success and mean steps over the last N episodes")
    args = parser.parse_args()
    if args.window is not None and args.window < 1:
        parser.error("--window must be a positive number of episodes")

    jobs = [(RunConfig(agent=args.agent, preset=args.preset, seed=seed, episodes=args.episodes,
                       agent_options=parse_assignments(args.agent_options, "--set"),
                       task_options=parse_assignments(args.task_options, "--task-option")
                       ).validate(), args.runs_root) for seed in args.seeds]
    with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
        results = sorted(pool.map(run_seed, jobs), key=lambda r: r[0])

    print(f"agent {args.agent}, preset {args.preset}, overrides {args.agent_options}, "
          f"task options {args.task_options}, {args.episodes} episodes")
    extra = f" last-{args.window} success / mean steps |" if args.window else ""
    print("| seed | first ep. at 100-ep success >= 0.9 | best 100-ep success | "
          "last-100 success | last-100 mean steps | wall s (all sessions) |" + extra)
    print("|---|---|---|---|---|---|" + ("---|" if extra else ""))
    learned = reached_target = short = 0
    for seed, metrics, error, wall in results:
        if error:
            print(f"| {seed} | error: {error} | | | | |" + (" |" if extra else ""))
            continue
        reached = np.array([m["reached"] for m in metrics], dtype=float)
        steps = np.array([m["steps"] for m in metrics], dtype=float)
        first = first_success(reached)
        best = (np.convolve(reached, np.ones(100) / 100, mode="valid").max()
                if len(reached) >= 100 else reached.mean())
        reached_target += first is not None
        short += steps[-100:].mean() <= 250
        learned += first is not None and steps[-100:].mean() <= 250
        window = (f" {reached[-args.window:].mean():.2f} / {steps[-args.window:].mean():.0f} |"
                  if extra else "")
        print(f"| {seed} | {first if first else 'never'} | {best:.2f} | "
              f"{reached[-100:].mean():.2f} | {steps[-100:].mean():.0f} | {wall:.0f} |" + window)
    n = len(results)
    print(f"seeds reaching a 100-episode success >= 0.9: {reached_target} of {n}; "
          f"last-100 mean steps <= 250: {short} of {n}; both (the target): {learned} of {n}")


if __name__ == "__main__":
    main()
