"""Can a robot reach the goal in a scene at all? A scripted goal-seeking driver, no learning.

    python scripts/studies/terrain_reach.py --robot four_wheeled --scene terrain [--layouts 100]

The driver knows the true poses and steers straight for the goal (it ignores the obstacle):
turn = clip(2 * heading error), forward = max(0, 1 - |heading error|), each scaled to the
wheel command range. What stops *this* driver is the scene or the robot, not learning: a step
it cannot climb, casters that lift the wheels, a slope it slides off. It prints the share of
layouts (episodes of reach_avoid from seeds SEED, SEED+1, ...) on which it reaches the goal,
and where it stood at the end of each failed one (against the obstacle, which it does not
steer round, or elsewhere: what the scene or the robot stopped). It found the terrain's two corner steps
(its ramps on three sides left the plateau's corners a 0.3 m step) and the paper robot's
rigid casters at a ramp's foot (docs/variants.md).
"""

from __future__ import annotations

import argparse

import numpy as np

from chaos_mj import tasks


def goal_seeking_action(physics, action_spec) -> np.ndarray:
    """Wheel commands towards the goal: left = fwd - turn, right = fwd + turn, the left
    group and the right group alike for a robot with more than two wheels."""
    to_goal = physics.goal_xy() - physics.robot_xy()
    error = np.arctan2(to_goal[1], to_goal[0]) - physics.robot_heading()
    error = (error + np.pi) % (2 * np.pi) - np.pi
    turn = np.clip(2.0 * error, -1.0, 1.0)
    forward = max(0.0, 1.0 - abs(error))
    left, right = np.clip([forward - turn, forward + turn], -1.0, 1.0)
    n = action_spec.shape[0]
    sides = np.array([left] * (n // 2) + [right] * (n - n // 2))
    return action_spec.minimum + (sides + 1.0) / 2.0 * (action_spec.maximum - action_spec.minimum)


def drive(env) -> tuple[bool, int, np.ndarray, bool]:
    """One episode of the driver: (goal reached, steps, final robot xy, whether it ended
    against the obstacle, which it does not steer round)."""
    timestep, steps = env.reset(), 0
    while not timestep.last():
        timestep = env.step(goal_seeking_action(env.physics, env.action_spec()))
        steps += 1
    physics = env.physics
    return (bool(env.task.step_facts()[0]), steps, physics.robot_xy().copy(),
            bool(physics.obstacle_contact()))


def survey(robot: str, scene: str, layouts: int, seed: int = 0) -> list[tuple]:
    """(layout seed, reached, steps, final xy, at the obstacle) for each of ``layouts``
    episodes."""
    rows = []
    for layout_seed in range(seed, seed + layouts):
        env = tasks.load("reach_avoid", seed=layout_seed, robot=robot, scene=scene)
        rows.append((layout_seed, *drive(env)))
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robot", default="two_wheeled")
    parser.add_argument("--scene", default="terrain")
    parser.add_argument("--layouts", type=int, default=100)
    parser.add_argument("--seed", type=int, default=987_654, help="first layout seed")
    args = parser.parse_args(argv)
    rows = survey(args.robot, args.scene, args.layouts, args.seed)
    reached = sum(row[1] for row in rows)
    blocked = sum(not ok and at_obstacle for _, ok, _, _, at_obstacle in rows)
    print(f"{args.robot} on {args.scene}: the goal-seeking driver reached the goal on "
          f"{reached} of {len(rows)} layouts; {blocked} of the others ended against the "
          f"obstacle, {len(rows) - reached - blocked} elsewhere")
    for layout_seed, ok, steps, xy, at_obstacle in rows:
        if not ok:
            where = "against the obstacle" if at_obstacle else "clear of the obstacle"
            print(f"  layout {layout_seed}: not reached in {steps} steps, ended at "
                  f"({xy[0]:.2f}, {xy[1]:.2f}), {where}")


if __name__ == "__main__":
    main()
