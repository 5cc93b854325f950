"""``chaos-mj look``: run a short episode of a task and print what the two sensors see."""

from __future__ import annotations

import numpy as np

from chaos_mj.errors import UserError

NAME = "look"
HELP = "run a short episode with a fixed command and print what the sensors see"

_SHADES = " .:-=+*#%@"


def add_arguments(parser):
    parser.add_argument("--task", default="reach_avoid", help="task name (default reach_avoid)")
    parser.add_argument("--seed", type=int, default=0, help="task seed (default 0)")
    parser.add_argument("--steps", type=int, default=20, help="control steps to run (default 20)")
    parser.add_argument("--action", type=float, nargs=2, default=(0.5, 0.3),
                        metavar=("LEFT", "RIGHT"), help="wheel commands in [-0.5, 0.5]")


def _strip(cells: np.ndarray) -> str:
    """72 cells as characters, darker = closer; cell 0 (straight ahead) first."""
    levels = np.minimum((cells * len(_SHADES)).astype(int), len(_SHADES) - 1)
    levels[(cells > 0) & (levels == 0)] = 1  # anything seen shows
    return "".join(_SHADES[i] for i in levels)


def run(args) -> int:
    from chaos_mj import tasks

    if args.steps < 1:
        raise UserError(f"--steps must be positive, got {args.steps}")
    try:
        env = tasks.load(args.task, seed=args.seed)
    except tasks.TaskError as exc:
        raise UserError(str(exc)) from None
    ts = env.reset()
    print(f"task {args.task}, seed {args.seed}; cells: 0 = heading, counter-clockwise, 5 deg each")
    for step in range(args.steps + 1):
        if step in (0, args.steps) or ts.last():
            x, y, heading = env.physics.robot_pose()
            print(f"step {step:4d}  robot ({x:6.2f}, {y:6.2f}) heading {np.degrees(heading):7.1f} deg"
                  f"  reward {ts.reward if ts.reward is not None else 0.0:+.2f}")
            print(f"  goal     |{_strip(ts.observation['goal'])}|")
            print(f"  obstacle |{_strip(ts.observation['obstacle'])}|")
        if ts.last() or step == args.steps:
            break
        ts = env.step(np.asarray(args.action, dtype=float))
    return 0
