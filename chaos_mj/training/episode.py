"""One episode of a learner on a dm_control task, with the per-episode statistics."""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np


class DivergedError(RuntimeError):
    """The learner produced a non-finite action: its weights blew up."""


def observation_vector(observation) -> np.ndarray:
    """The learner's input: goal cells, then obstacle cells (144 floats for reach_avoid)."""
    return np.concatenate([observation["goal"], observation["obstacle"]])


SATURATION_LEVEL = 0.45
"""|x| above this counts a hidden unit as saturated (outputs lie in (-0.5, 0.5))."""


@dataclasses.dataclass
class EpisodeStats:
    """What one episode did; the columns of a run's metrics table."""

    steps: int
    reached: bool
    contact_steps: int
    ret: float
    mean_abs_td: float
    mean_output_change: float
    hidden_saturation: float
    """Mean fraction of hidden units with |x| > SATURATION_LEVEL over the episode's steps."""


def run_episode(env, agent, learn: bool = True,
                on_step: Callable | None = None) -> EpisodeStats:
    """Run ``agent`` on ``env`` from ``env.reset()`` until the episode ends.

    ``on_step(env, timestep, action)`` is called after every reset and step (the action is
    the one about to be applied, None at the end), e.g. to record a trajectory or a frame.
    """
    ts = env.reset()
    action = agent.begin_episode(observation_vector(ts.observation))
    steps = contact_steps = 0
    ret = abs_td = change = saturation = 0.0
    saturation += _saturation(agent)
    if on_step is not None:
        on_step(env, ts, action)
    while action is not None:
        if not (math.isfinite(action[0]) and math.isfinite(action[1])):
            raise DivergedError(f"non-finite action {action.tolist()} at step {steps}")
        ts = env.step(action)
        steps += 1
        ret += ts.reward
        contact_steps += env.task.touching_obstacle
        action = agent.observe(ts.reward, observation_vector(ts.observation), ts.discount,
                               ts.last(), learn=learn)
        abs_td += abs(agent.last_td)
        if action is not None:
            change += agent.last_output_change
            saturation += _saturation(agent)
        if on_step is not None:
            on_step(env, ts, action)
    acted = max(steps, 1)
    return EpisodeStats(steps=steps, reached=bool(env.task.reached_goal),
                        contact_steps=int(contact_steps), ret=ret, mean_abs_td=abs_td / acted,
                        mean_output_change=change / acted, hidden_saturation=saturation / (steps + 1))


def _saturation(agent) -> float:
    x = agent.x  # read-only look at the hidden outputs, no copy
    return float(np.count_nonzero(np.abs(x) > SATURATION_LEVEL)) / x.size
