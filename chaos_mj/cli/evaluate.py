"""``chaos-mj evaluate``: a sweep's or a run's checkpoints scored frozen on fresh layouts,
episodes to a success of 0.9, last-500 steps and, on request, the exponents over learning
(`chaos_mj.experiments.evaluate`)."""

from __future__ import annotations

import json
from pathlib import Path

from chaos_mj.errors import UserError
from chaos_mj.experiments.evaluate import FROZEN_TARGET

NAME = "evaluate"
HELP = ("score every run of sweep outputs or run directories: frozen success on fresh layouts, "
        "episodes to 0.9, last-500 steps, exponents over the checkpoints")


def add_arguments(parser):
    parser.add_argument("dirs", type=Path, nargs="+", metavar="DIR",
                        help="a `chaos-mj sweep` output (all its runs) or a run directory")
    parser.add_argument("--layouts", type=int, default=200,
                        help="fresh random layouts of each frozen score (default 200)")
    parser.add_argument("--lyapunov-every", type=int, default=0, metavar="K",
                        help="exponents of the checkpoints at episodes 0, K, 2K, ... and the "
                             "last (default 0: none)")
    parser.add_argument("--episodes", type=int, default=None, metavar="N",
                        help="cut every run to its first N episodes (a checkpoint of each)")
    parser.add_argument("--workers", type=int, default=2,
                        help="runs scored at once, one process each (default 2)")
    parser.add_argument("--frozen-target", type=float, default=FROZEN_TARGET, metavar="P",
                        help=f"the frozen success a seed's count needs (default {FROZEN_TARGET:g})")
    parser.add_argument("--json", type=Path, metavar="FILE",
                        help="also write every run's numbers here")


def run(args) -> int:
    from chaos_mj.experiments.evaluate import evaluate_runs, table
    from chaos_mj.paths import check_writable

    if not 0.0 <= args.frozen_target <= 1.0:
        raise UserError(f"--frozen-target must be within [0, 1], got {args.frozen_target:g}")
    if args.json:  # before the scoring, which takes minutes
        check_writable(args.json, "--json")
    rows = evaluate_runs(args.dirs, layouts=args.layouts, lyapunov_every=args.lyapunov_every,
                         episodes=args.episodes, workers=args.workers)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    print(table(rows, frozen_target=args.frozen_target))
    return 0
