"""Trajectories before/after learning on fixed layouts, in the robot's frame (Fig. 6b, 6c)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from chaos_mj.analysis.layouts import Case, _rotate, arena_of, collision_radius, trajectory_cases
from chaos_mj.training.episode import run_episode


# ---------------------------------------------------------------------------- trajectories

@dataclasses.dataclass
class Trajectory:
    """One rollout (learn=False) from a fixed layout, in the robot's starting frame."""

    bearing: int
    path: np.ndarray
    """(n, 2) robot centre, robot frame: start at (0, 0) facing +y."""
    goal_rel: tuple[float, float]
    obstacle_rel: tuple[float, float]
    goal_radius: float
    obstacle_radius: float
    collision_radius: float
    walls: np.ndarray
    """(5, 2) corners of the walls' inner faces in the robot frame (closed polygon)."""
    steps: int
    reached: bool
    """The task's success fact at the end (reach_avoid: the goal was reached)."""
    contact_steps: int
    """Steps on which a counted fact held, summed over the task's counted facts (reach_avoid:
    steps touching the obstacle)."""


def rollout_trajectories(agent_state: dict, agent, env, cases: list[Case]) -> list[Trajectory]:
    """Roll out the learner from `agent_state` (learn=False) once per case, each from the
    same state, so rollouts from different checkpoints are comparable case by case."""
    sizes = arena_of(env)
    trajectories = []
    for case in cases:
        agent.load_state_dict(agent_state)
        env.task.fixed_layout = case.layout
        origin = np.array(case.layout.robot_xy)
        to_robot_frame = -(case.layout.heading - math.pi / 2)
        points = []

        def record(env_, ts, action):
            points.append(_rotate(env_.task.robot_pose(env_.physics)[:2] - origin, to_robot_frame))

        stats = run_episode(env, agent, learn=False, on_step=record)
        corners = np.array([(-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1)]) * sizes.half_size
        walls = np.array([_rotate(c - origin, to_robot_frame) for c in corners])
        counted = sum(stats.facts[fact.column] for fact in env.task.EPISODE_FACTS if fact.counted)
        trajectories.append(Trajectory(
            case.bearing, np.array(points), case.goal_rel, case.obstacle_rel, sizes.goal_radius,
            sizes.obstacle_radius, collision_radius(sizes), walls, stats.steps,
            bool(stats.success), int(counted)))
    return trajectories


def checkpoint_trajectories(checkpoint_path) -> tuple[int, list[Trajectory]]:
    """(episode, trajectories) of a saved checkpoint on its run's task, 8 fixed layouts."""
    from chaos_mj.training import checkpoints as checkpoint
    from chaos_mj.training import load_agent, make_env

    loaded = load_agent(checkpoint_path)
    env = make_env(loaded.run_config)
    state = checkpoint.load(checkpoint_path).agent_state
    return loaded.episode, rollout_trajectories(state, loaded.agent, env, trajectory_cases(env))


def summarise_trajectories(trajectories: list[Trajectory]) -> dict:
    """Successes ("reached"), mean steps, rollouts in which a counted fact held ("touched":
    reach_avoid's obstacle) and the steps it held."""
    return {"reached": sum(t.reached for t in trajectories), "cases": len(trajectories),
            "mean_steps": float(np.mean([t.steps for t in trajectories])),
            "touched": sum(t.contact_steps > 0 for t in trajectories),
            "contact_steps": int(sum(t.contact_steps for t in trajectories))}
