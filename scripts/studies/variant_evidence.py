"""Evidence for the shipped 3-D variants: training runs, their learning curves and frozen tests.

    python scripts/studies/variant_evidence.py train VARIANT --seed S [--episodes 3000] [--out OUT]
    python scripts/studies/variant_evidence.py report [--fresh 100] [--out OUT]
    python scripts/studies/variant_evidence.py videos [VARIANT ...] [--out OUT]

``train`` trains the chaotic learner (default preset) on one variant and seed into
``OUT/<variant>-seed<S>`` (resuming it if it is there; OUT defaults to runs/variants).
``report`` reads every such run and writes ``OUT/summary.md`` (success rate and mean steps
over the last 500 episodes; frozen-policy success, learn=False, on ``--fresh`` random layouts
from a layout seed no run trained on) and the learning curves ``OUT/<variant>.png``.
``videos [VARIANT ...]`` renders, per variant (default all), seed 0's policy before and after
learning on the same 3 layouts (what ``chaos-mj render --compare-initial`` shows) into
``OUT/<variant>.mp4``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

VARIANTS = {
    "four_wheeled": {"robot": "four_wheeled"},
    "terrain": {"scene": "terrain"},
    "heights": {"robot": "four_wheeled", "scene": "heights", "sensor_elevations": [0, 15, -15],
                "merge_rings": True},
    "terrain_four_wheeled": {"robot": "four_wheeled", "scene": "terrain"},
}
"""Variant name -> task options of reach_avoid (each a real 3-D case; docs/variants.md)."""
DEFAULT_OUT = Path("runs/variants")
"""Where the runs and the report go unless --out says otherwise."""
FRESH_LAYOUT_SEED = 987_654  # not a training seed's layout stream
LAST = 500


def run_dir(out: Path, variant: str, seed: int) -> Path:
    return Path(out) / f"{variant}-seed{seed}"


def train_variant(out: Path, variant: str, seed: int, episodes: int) -> Path:
    from chaos_mj.training import RunConfig, train

    path = run_dir(out, variant, seed)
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


def trained_runs(out: Path):
    """(variant, seed, run directory, metrics, success column) of every variant's run of
    seed 0 and 1 that has metrics, in VARIANTS order."""
    from chaos_mj.training import RunDirectory

    for variant in VARIANTS:
        for seed in (0, 1):
            path = run_dir(out, variant, seed)
            if (path / "metrics.csv").is_file():
                run = RunDirectory(path)
                yield variant, seed, path, run.read_metrics(), run.success_column()


def report(out: Path, layouts: int) -> str:
    from chaos_mj.experiments.sweep.stats import success_flags
    from chaos_mj.viz.plots import Series, learning_curves

    lines = ["| variant | seed | episodes | success (last 500) | mean steps (last 500) | "
             "contact steps (last 500) | tipped (last 500) | "
             f"frozen success ({layouts} fresh layouts) |", "|---" * 8 + "|"]
    series = {}
    for variant, seed, path, metrics, column in trained_runs(out):
        last = metrics[-LAST:]
        success = np.mean(success_flags(last, column))
        steps = np.mean([r["steps"] for r in last])
        tipped = np.mean([r.get("tipped", 0) for r in last])
        contact = np.mean([r["contact_steps"] for r in last])
        frozen = frozen_success(path, layouts)
        lines.append(f"| {variant} | {seed} | {len(metrics)} | {success:.3f} | {steps:.1f} | "
                     f"{contact:.1f} | {tipped:.3f} | {frozen:.2f} |")
        series.setdefault(variant, []).append(Series(f"{variant} seed {seed}", metrics, [], None))
    for variant, curves in series.items():
        learning_curves(curves, Path(out) / f"{variant}.png")
    lines += ["", "Learning curves, success rate (mean steps) per block of 500 episodes:", "",
              "| variant | seed | " + " | ".join(f"{b + 1}-{b + 500}" for b in range(0, 3000, 500))
              + " |", "|---|---" + "|---" * 6 + "|"]
    for variant, seed, _, metrics, column in trained_runs(out):
        cells = []
        for b in range(0, 3000, 500):
            block = metrics[b:b + 500]
            cells.append(f"{np.mean(success_flags(block, column)):.2f} "
                         f"({np.mean([r['steps'] for r in block]):.0f})" if block else "-")
        lines.append(f"| {variant} | {seed} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    (Path(out) / "summary.md").write_text(text)
    return text


def videos(out: Path, names=()) -> None:
    """Per variant, seed 0's policy before learning (a row above) and after it, on the
    same 3 random layouts (layout seed 0), in the default video options."""
    from chaos_mj.training import load_agent, make_agent
    from chaos_mj.viz.video import Subject, random_layouts, render_episodes

    for variant in names or VARIANTS:
        path = run_dir(out, variant, 0)
        if not (path / "config.json").is_file():
            continue
        loaded = load_agent(path)
        rows = [Subject("before learning (0 episodes)", make_agent(loaded.run_config),
                        loaded.task_name, dict(loaded.task_options)),
                Subject(f"after learning ({loaded.episode} episodes)", loaded.agent,
                        loaded.task_name, dict(loaded.task_options))]
        starts = random_layouts(loaded.task_name, loaded.task_options, 3, seed=0)
        video = render_episodes(rows, starts, Path(out) / f"{variant}.mp4")
        print(f"wrote {video.path}: {video.frames} frames")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    where = argparse.ArgumentParser(add_help=False)
    where.add_argument("--out", type=Path, default=DEFAULT_OUT,
                       help=f"folder of the runs, the report and the videos ({DEFAULT_OUT})")
    sub = parser.add_subparsers(dest="what", required=True)
    t = sub.add_parser("train", parents=[where])
    t.add_argument("variant", choices=sorted(VARIANTS))
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--episodes", type=int, default=3000)
    r = sub.add_parser("report", parents=[where])
    r.add_argument("--fresh", type=int, default=100)
    v = sub.add_parser("videos", parents=[where])
    v.add_argument("variants", nargs="*", choices=sorted(VARIANTS) + [[]], default=[])
    args = parser.parse_args(argv)
    if args.what == "train":
        print(train_variant(args.out, args.variant, args.seed, args.episodes))
    elif args.what == "report":
        print(report(args.out, args.fresh), end="")
    else:
        videos(args.out, args.variants)
    return 0


if __name__ == "__main__":
    sys.exit(main())
