"""``chaos-mj states``: the actor's internal state at an event of the task's episodes (e.g. the
rooms task's button press), trained against untrained (`chaos_mj.experiments.states`)."""

from __future__ import annotations

from pathlib import Path

NAME = "states"
HELP = ("the actor's internal state at an event fact (e.g. a button pressed): its change over "
        "the input's, a PCA picture by phase, the exponent before and after; trained vs untrained")


def add_arguments(parser):
    parser.add_argument("run", type=Path, metavar="RUN",
                        help="a run directory (its latest checkpoint), or one of its checkpoint "
                             "files (RUN/checkpoints/epNNNNNN.npz)")
    parser.add_argument("--episodes", type=int, default=20,
                        help="frozen episodes of each learner (default 20)")
    parser.add_argument("--event", default=None, metavar="FACT",
                        help="the fact whose turning on is the event (default: the task's first "
                             "fact that is not its success; rooms: pressed)")
    parser.add_argument("--out", type=Path, default=None,
                        help="output folder (default: the run's directory)")
    parser.add_argument("--allow-changed-model", action="store_true",
                        help="use a run whose model files changed since it was made")


def run(args) -> int:
    from chaos_mj.experiments.states import CSV, FIGURE, TABLE, analyse_run, run_directory
    from chaos_mj.paths import check_writable

    out = args.out if args.out is not None else run_directory(args.run)
    if args.out is not None:
        check_writable(args.out, "--out", folder=True)
    print(analyse_run(args.run, episodes=args.episodes, event=args.event, out=args.out,
                      allow_changed_model=args.allow_changed_model))
    print(f"wrote {out / FIGURE}, {TABLE}, {CSV}")
    return 0
