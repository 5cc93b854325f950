"""The reach-avoid task as a Gymnasium environment (for conventional RL libraries).

    import gymnasium, tasks
    env = gymnasium.make("chaos_mj/ReachAvoid-v0", time_limit_steps=500)  # options -> tasks.load
    obs, info = env.reset(seed=0)     # obs: 144 floats in [0, 1], goal cells then obstacle cells
    obs, reward, terminated, truncated, info = env.step([0.5, 0.3])

Built from the dm_control task with ``shimmy.DmControlCompatibilityV0``, which maps the
task's discount 0 at the goal to ``terminated=True`` and the time limit (discount 1) to
``truncated=True``. ``reset(seed=s)`` replaces the task's ``RandomState`` with
``RandomState(s)`` (what shimmy does), so the same seed gives the same episode layouts and,
under the same actions, the same observations. ``info`` carries shimmy's
``timestep.discount`` / ``timestep.step_type`` plus ``obstacle_contact`` (the robot touches
the obstacle on this step).

Action: Box(-0.5, 0.5, (2,)), the left and right wheel commands.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from dm_control.mujoco import wrapper as mj_wrapper
from shimmy import DmControlCompatibilityV0

from chaos_mj import tasks
from chaos_mj.tasks.reach_avoid import GOAL_GROUP, OBSTACLE_GROUP

ENV_ID = tasks.GYM_ENV_ID  # registered on `import tasks`
SENSOR_KEYS = ("goal", "obstacle")  # order of the cells in the flat observation
RENDER_MODES = ["rgb_array"]


class FlatSensors(gymnasium.ObservationWrapper):
    """The dict of sensors as one Box: the goal cells first, then the obstacle cells.

    Written out instead of ``gymnasium.wrappers.FlattenObservation`` so that the order does
    not depend on how ``spaces.Dict`` sorts its keys. Every call returns a fresh array (the
    task's sensor buffers are not handed out).
    """

    def __init__(self, env: gymnasium.Env):
        super().__init__(env)
        boxes = [env.observation_space[key] for key in SENSOR_KEYS]
        self.observation_space = gymnasium.spaces.Box(
            low=np.concatenate([box.low for box in boxes]),
            high=np.concatenate([box.high for box in boxes]),
            dtype=np.float64)

    def observation(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        return np.concatenate([np.asarray(observation[key], dtype=np.float64)
                               for key in SENSOR_KEYS])


class ContactInfo(gymnasium.Wrapper):
    """Adds ``info["obstacle_contact"]``: whether the robot touches the obstacle now."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return obs, self._with_contact(info)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, float(reward), terminated, truncated, self._with_contact(info)

    def _with_contact(self, info: dict[str, Any]) -> dict[str, Any]:
        info = dict(info)
        info["obstacle_contact"] = bool(self.env.unwrapped._env.task.touching_obstacle)
        return info


def default_render_kwargs() -> dict[str, Any]:
    """Top-down camera with the goal's and obstacle's geom groups made visible."""
    scene_option = mj_wrapper.core.MjvOption()
    scene_option.geomgroup[GOAL_GROUP] = 1
    scene_option.geomgroup[OBSTACLE_GROUP] = 1
    return dict(camera_id="top", width=320, height=320, scene_option=scene_option)


def make_reach_avoid(render_mode: str | None = None, render_kwargs: dict | None = None,
                     task: str = "reach_avoid", **task_options) -> gymnasium.Env:
    """The Gymnasium environment of ``tasks.load(task, **task_options)``.

    ``render_mode="rgb_array"`` renders the top camera (``render_kwargs`` overrides any of
    camera_id, width, height, scene_option). A ``seed`` option seeds the task's generator
    at construction; ``reset(seed=)`` re-seeds it.
    """
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise tasks.TaskError(f"render_mode must be one of {RENDER_MODES} or None, "
                              f"got {render_mode!r}")
    dm_env = tasks.load(task, **task_options)
    kwargs = {**default_render_kwargs(), **(render_kwargs or {})}
    env = DmControlCompatibilityV0(dm_env, render_mode=render_mode, render_kwargs=kwargs)
    # shimmy's class-level metadata lists modes not offered here and sets render_fps to the
    # control period in ms; an instance attribute states what this environment does.
    env.metadata = {"render_modes": RENDER_MODES, "render_fps": 1.0 / dm_env.control_timestep()}
    return ContactInfo(FlatSensors(env))


make_reach_avoid.metadata = {"render_modes": RENDER_MODES, "render_fps": 5}

