"""Evidence for the shipped 3-D variants: training runs, their learning curves and frozen tests.

    python scripts/variant_evidence.py train VARIANT --seed S [--episodes 3000]
    python scripts/variant_evidence.py report [--fresh 100]
    python scripts/variant_evidence.py videos

``train`` trains the chaotic learner (default preset) on one variant and seed into
``runs/variants/<variant>-seed<S>`` (resuming it if it is there). ``report`` reads every
such run and writes ``runs/variants/summary.md`` (success rate and mean steps over the last
500 episodes; frozen-policy success, learn=False, on ``--fresh`` random layouts from a
layout seed no run trained on) and the learning curves ``runs/variants/<variant>.png``.
``videos [VARIANT ...]`` renders, per variant (default all), seed 0's policy before and after learning on the same 3
layouts (``chaos-mj render --compare-initial``) into ``runs/variants/<variant>.mp4``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

VARIANTS = {
    "four_wheeled": {"robot": "four_wheeled"},
    "terrain": {"scene": "terrain"},
    "heights": {"robot": "four_wheeled", "scene": "heights", "sensor_elevations": [0, 15, -15]},
    "terrain_four_wheeled": {"robot": "four_wheeled", "scene": "terrain"},
}
"""Variant name -> task options of reach_avoid (each a real 3-D case; docs/variants.md)."""
ROOT = Path("runs/variants")
FRESH_LAYOUT_SEED = 987_654  # not a training seed's layout stream
LAST = 500


def run_dir(variant: str, seed: int) -> Path:
    return ROOT / f"{variant}-seed{seed}"


def train_variant(variant: str, seed: int, episodes: int) -> Path:
    from chaos_mj.training import RunConfig, train

    path = run_dir(variant, seed)
    if (path / "config.json").is_file():
        train(None, path, resume=True, episodes=episodes, progress=False)
    else:
        train(RunConfig(task_options=dict(VARIANTS[variant]), episodes=episodes, seed=seed),
              path, progress=False)
    return path


def frozen_success(path: Path, layouts: int) -> float:
    """Success of the run's last checkpoint with learning off on fresh random layouts
    (kept in the run's frozen.json, keyed by checkpoint and layout count)."""
    import json

    from chaos_mj.training import checkpoints

    key = f"{checkpoints.latest(path / 'checkpoints').name}:{layouts}"
    cache = path / "frozen.json"
    saved = json.loads(cache.read_text()) if cache.is_file() else {}
    if key not in saved:
        saved[key] = _frozen_success(path, layouts)
        cache.write_text(json.dumps(saved, indent=1) + "\n")
    return saved[key]


def _frozen_success(path: Path, layouts: int) -> float:
    from chaos_mj import tasks
    from chaos_mj.training import load_agent
    from chaos_mj.training.episode import run_episode

    loaded = load_agent(path)
    env = tasks.load(loaded.task_name, seed=FRESH_LAYOUT_SEED, **loaded.task_options)
    wins = 0
    for _ in range(layouts):
        wins += bool(run_episode(env, loaded.agent, learn=False).success)
    return wins / layouts


def report(layouts: int) -> str:
    from chaos_mj.experiments.sweep.stats import success_flags
    from chaos_mj.training.run_dir import RunDirectory
    from chaos_mj.viz.plots import Series, learning_curves

    lines = ["| variant | seed | episodes | success (last 500) | mean steps (last 500) | "
             "contact steps (last 500) | tipped (last 500) | "
             f"frozen success ({layouts} fresh layouts) |", "|---" * 8 + "|"]
    for variant in VARIANTS:
        series = []
        for seed in (0, 1):
            path = run_dir(variant, seed)
            if not (path / "metrics.csv").is_file():
                continue
            run = RunDirectory(path)
            metrics, column = run.read_metrics(), run.success_column()
            last = metrics[-LAST:]
            success = np.mean(success_flags(last, column))
            steps = np.mean([r["steps"] for r in last])
            tipped = np.mean([r.get("tipped", 0) for r in last])
            contact = np.mean([r["contact_steps"] for r in last])
            frozen = frozen_success(path, layouts)
            lines.append(f"| {variant} | {seed} | {len(metrics)} | {success:.3f} | {steps:.1f} | "
                         f"{contact:.1f} | {tipped:.3f} | {frozen:.2f} |")
            series.append(Series(f"{variant} seed {seed}", metrics, [], None))
        if series:
            learning_curves(series, ROOT / f"{variant}.png")
    lines += ["", "Learning curves, success rate (mean steps) per block of 500 episodes:", "",
              "| variant | seed | " + " | ".join(f"{b + 1}-{b + 500}" for b in range(0, 3000, 500))
              + " |", "|---|---" + "|---" * 6 + "|"]
    for variant in VARIANTS:
        for seed in (0, 1):
            path = run_dir(variant, seed)
            if not (path / "metrics.csv").is_file():
                continue
            run = RunDirectory(path)
            metrics, column = run.read_metrics(), run.success_column()
            cells = []
            for b in range(0, 3000, 500):
                block = metrics[b:b + 500]
                cells.append(f"{np.mean(success_flags(block, column)):.2f} "
                             f"({np.mean([r['steps'] for r in block]):.0f})" if block else "-")
            lines.append(f"| {variant} | {seed} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    (ROOT / "summary.md").write_text(text)
    return text


def videos(names=()) -> None:
    from chaos_mj.cli import main as cli

    for variant in names or VARIANTS:
        path = run_dir(variant, 0)
        if (path / "config.json").is_file():
            cli(["render", str(path), "--compare-initial", "--episodes", "3",
                 "-o", str(ROOT / f"{variant}.mp4")])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    t = sub.add_parser("train")
    t.add_argument("variant", choices=sorted(VARIANTS))
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--episodes", type=int, default=3000)
    r = sub.add_parser("report")
    r.add_argument("--fresh", type=int, default=100)
    v = sub.add_parser("videos")
    v.add_argument("variants", nargs="*", choices=sorted(VARIANTS) + [[]], default=[])
    args = parser.parse_args(argv)
    if args.what == "train":
        print(train_variant(args.variant, args.seed, args.episodes))
    elif args.what == "report":
        print(report(args.fresh), end="")
    else:
        videos(args.variants)
    return 0


if __name__ == "__main__":
    sys.exit(main())
