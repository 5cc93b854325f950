"""``chaos-mj look``: run a short episode of a task and print what its sensors see."""

from __future__ import annotations

import math

import numpy as np

from chaos_mj.cli import _variant_flags
from chaos_mj.errors import UserError

NAME = "look"
HELP = "run a short episode with a fixed command and print what the sensors see"

_SHADES = " .:-=+*#%@"


def add_arguments(parser):
    parser.add_argument("--task", default="reach_avoid",
                        help="task name or MODULE:FUNCTION (default reach_avoid)")
    parser.add_argument("--task-option", dest="task_options", action="append", default=[],
                        metavar="NAME=VALUE", help="task option, e.g. obstacle_radius=2 (repeatable)")
    _variant_flags.add(parser)
    parser.add_argument("--seed", type=int, default=0, help="task seed (default 0)")
    parser.add_argument("--steps", type=int, default=20, help="control steps to run (default 20)")
    parser.add_argument("--action", type=float, nargs="+", default=None, metavar="VALUE",
                        help="the command applied every step (default: the top of the action "
                             "range, the last value at 60 %%: 0.5 0.3 on reach_avoid, a curve "
                             "to the right)")


def strip(cells: np.ndarray) -> str:
    """Cells as characters, darker = closer; cell 0 first."""
    cells = np.ravel(cells)
    levels = np.minimum((cells * len(_SHADES)).astype(int), len(_SHADES) - 1)
    levels[(cells > 0) & (levels == 0)] = 1  # anything seen shows
    return "".join(_SHADES[i] for i in levels)


def default_action(spec) -> np.ndarray:
    """reach_avoid's (0.5, 0.3) from its bounds: the top of the range, the last at 60 %."""
    action = np.array(np.broadcast_to(spec.maximum, spec.shape), dtype=float)
    action[-1] *= 0.6
    return action


def look(task: str, task_options: dict, seed: int, steps: int, action=None) -> None:
    """Print every observation array of a short episode as a strip, at its start and end."""
    from chaos_mj import tasks

    if steps < 1:
        raise UserError(f"--steps must be positive, got {steps}")
    try:
        env = tasks.load(task, seed=seed, **task_options)
    except tasks.TaskError as exc:
        raise UserError(str(exc)) from None
    spec = env.action_spec()
    command = default_action(spec) if action is None else np.asarray(action, dtype=float)
    if command.shape != spec.shape or not all(map(math.isfinite, command)):
        raise UserError(f"--action must be {int(np.prod(spec.shape))} finite numbers, "
                        f"got {list(action)}")
    ts = env.reset()
    names = list(ts.observation)
    width = max(map(len, names))
    print(f"task {task}, seed {seed}, action {command.tolist()}; each strip: cell 0 first")
    for step in range(steps + 1):
        if step in (0, steps) or ts.last():
            where = ""
            if hasattr(env.task, "robot_pose"):
                x, y, heading = env.task.robot_pose(env.physics)
                where = f"  robot ({x:6.2f}, {y:6.2f}) heading {np.degrees(heading):7.1f} deg"
            print(f"step {step:4d}{where}  reward {ts.reward if ts.reward is not None else 0.0:+.2f}")
            for name in names:
                print(f"  {name:<{width}} |{strip(ts.observation[name])}|")
        if ts.last() or step == steps:
            break
        ts = env.step(command)


def run(args) -> int:
    from chaos_mj.training.config import parse_assignments

    look(args.task, {**parse_assignments(args.task_options, "--task-option"),
                     **_variant_flags.options(args)}, args.seed,
         args.steps, args.action)
    return 0
