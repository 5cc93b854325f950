"""Can the robot turn away from a wall it is pushing against?

    python scripts/wall_turn.py [--left 0.5] [--right 0.25] [--steps 50] [--robot NAME|PATH]

The sensors see only the goal and the obstacle, so a robot at a wall sees nothing of it. This
holds one wheel command (left, right) for `--steps` control steps twice: from the field's
centre facing +x, and from 0.1 m off the south wall facing it (the chassis meets the wall on
the first step). It prints the heading change (degrees, unwrapped: several turns count) and
the distance covered in each, and the ratio of the two heading changes.

On the default robot a command that is mostly forward with some turn barely turns it at the
wall: the blocked wheels' velocity servos both push at their force limit, so the difference
between the commands no longer shows as a difference in torque, and the tyres' grip stops any
slide along the wall (docs/learning_history.md, "What the time-outs are").
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from chaos_mj import tasks
from chaos_mj.tasks.base import Layout

WALL_GAP = 0.1
"""Start distance between the chassis and the south wall (m)."""


def hold_command(command, steps: int, at_wall: bool, robot: str | None = None) -> dict:
    """{"turn_deg": unwrapped heading change, "distance": m} after `steps` steps of `command`."""
    options = {} if robot is None else {"robot": robot}
    env = tasks.load("reach_avoid", seed=0, **options)
    if at_wall:
        y = -env.task.arena(env.physics).half_size + env.physics.robot_radius() + WALL_GAP
        layout = Layout((0.0, y), -math.pi / 2, (8.0, 8.0))
    else:
        layout = Layout((0.0, 0.0), 0.0, (8.0, -8.0))
    env.task.fixed_layout = layout
    env.reset()
    start = env.physics.robot_xy().copy()
    headings = [env.physics.robot_heading()]
    for _ in range(steps):
        env.step(np.asarray(command, dtype=float))
        headings.append(env.physics.robot_heading())
    turn = np.unwrap(headings)[-1] - headings[0]
    return {"turn_deg": math.degrees(turn),
            "distance": float(np.linalg.norm(env.physics.robot_xy() - start))}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--left", type=float, default=0.5, help="left wheel command (default 0.5)")
    parser.add_argument("--right", type=float, default=0.25,
                        help="right wheel command (default 0.25)")
    parser.add_argument("--steps", type=int, default=50, help="control steps (default 50)")
    parser.add_argument("--robot", default=None,
                        help="robot variant: a shipped name or an MJCF path")
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error("--steps must be positive")
    if not all(math.isfinite(v) and abs(v) <= 0.5 for v in (args.left, args.right)):
        parser.error("--left and --right must be commands in [-0.5, 0.5]")
    command = (args.left, args.right)
    try:
        open_field = hold_command(command, args.steps, at_wall=False, robot=args.robot)
        wall = hold_command(command, args.steps, at_wall=True, robot=args.robot)
    except tasks.TaskError as exc:
        print(f"wall_turn: error: {exc}", file=sys.stderr)
        return 2
    # a straight command's turn is noise: no ratio for it
    ratio = (f"{wall['turn_deg'] / open_field['turn_deg']:.2f} of the open-field turn"
             if abs(open_field["turn_deg"]) >= 1.0 else "no turn to compare")
    print(f"command left {args.left:g}, right {args.right:g} for {args.steps} steps: "
          f"in the open the robot turns {open_field['turn_deg']:+.0f} deg and covers "
          f"{open_field['distance']:.2f} m; facing a wall {WALL_GAP:g} m away it turns "
          f"{wall['turn_deg']:+.0f} deg and covers {wall['distance']:.2f} m "
          f"({ratio})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
