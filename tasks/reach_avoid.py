"""Reach-avoid: a two-wheeled robot reaches a goal while avoiding an obstacle.

The task of Shibata & Goto (RLDM 2017, Fig. 5) in MuJoCo. A 20 x 20 field centred at the
origin with walls at +-10; a goal disc of radius 1 at (0, 8); an obstacle of radius 1.5 and
the robot (radius 0.5) placed at random, the robot with a random heading, every episode.

Observation: two omnidirectional visual sensors of 72 cells (5 degrees each, cell 0 on the
heading, counter-clockwise): ``goal`` sees only the goal, ``obstacle`` only the obstacle
(see ``tasks.vision``). Action: two wheel commands in [-0.5, 0.5] (left, right), clipped to
that range and mapped linearly onto the wheel actuators' speed range (0.5 = full forward).
Reward: ``goal_reward`` when the robot comes into the goal area (the episode ends there with
discount 0), ``obstacle_penalty`` on each step the robot touches the obstacle, 0 otherwise.
Episodes are cut after ``time_limit_steps`` control steps (discount 1).

Other robots and scenes (options ``robot``, ``scene``; docs/variants.md) make 3-D variants:
rays in the sensor site's frame with optional elevation rings, MuJoCo's contacts with any
obstacle-group geom, spawns on the terrain checked for collisions, and episodes that end
when the robot tips over (the ``tipped`` fact). The default robot in the default scene is
the paper's task above, unchanged.

The task class below holds the rules; its parts live beside it: ``tasks.paths`` (the paper's
arena or a 3-D variant, and the contact test, drive and sensor frame bound to the physics),
``tasks.changes`` (the environment changes), ``tasks.goal_floor`` (the goal sensor's
read-out), ``tasks.vision`` (the ray sensors), ``tasks.arena`` (the MuJoCo physics).
"""

from __future__ import annotations

import collections
import math

import numpy as np
from dm_control.rl import control
from dm_control.utils import containers
from dm_env import specs

from chaos_mj.tasks.base import Arena, ChaosTask, Fact, Layout, layout_numbers
from chaos_mj.tasks.arena import (  # noqa: F401 (Physics & co. are part of this task's API)
    CONTACT_TOLERANCE, GOAL_GROUP, OBSTACLE_GROUP, Physics, heading_of, load_physics,
    site_position,
)
from chaos_mj.tasks import changes, paths
from chaos_mj.tasks.errors import TaskError
from chaos_mj.tasks.goal_floor import raise_to_floor
from chaos_mj.tasks.paths import ACTION_LIMIT
from chaos_mj.tasks.reach_avoid_config import (  # noqa: F401
    FIELD_HALF_SIZE,
    ReachAvoidConfig,
    changed_defaults,
)
from chaos_mj.tasks.vision import OmniVision

SUITE = containers.TaggedTasks()

PRESETS = {"paper": {"goal_drive_floor": 0}}
"""Named settings of this task's options (`chaos_mj.tasks.preset_options`): "paper", the
paper's plain goal cells (no floor under the goal sensor's drive)."""


class ReachAvoid(ChaosTask):
    """Reach the goal, avoid the obstacle; the paper's reward and episode rules.

    The robot and scene pick one of two code paths (`tasks.paths`: the paper's arena or a 3-D
    variant), and the environment changes (`tasks.changes`) are built once from the options.
    """

    EPISODE_FACTS = (Fact("reached", counted=False, label="goal reached", success=True),
                     Fact("contact_steps", counted=True, label="touched obstacle"))
    RENDER_GEOM_GROUPS = (GOAL_GROUP, OBSTACLE_GROUP)  # seen only by the sensors otherwise
    RENDER_CAMERAS = ("top", "follow")  # the scene and robot contracts (or stand-ins)
    LAYOUT_VALUES = ("x", "y", "heading_deg", "ox", "oy")

    def __init__(self, config: ReachAvoidConfig, random=None):
        super().__init__(random=random)
        self.config = config
        self.fixed_layout: Layout | None = None
        """Set to a Layout to start every following episode from it instead of at random."""
        self.last_layout: Layout | None = None
        self._vision: OmniVision | None = None
        self._reached = False
        self._contact = False
        self._tipped = False
        self._path = paths.choose(config)
        self.paper_arena = isinstance(self._path, paths.PaperArenaPath)
        """The default robot in the default scene: the paper's exact, flat, 2-D path."""
        self.sensor_frame = config.sensor_frame or self._path.SENSOR_FRAME
        if self._path.EXTRA_FACTS:  # a variant can tip over: one more metrics column
            self.EPISODE_FACTS = self.EPISODE_FACTS + self._path.EXTRA_FACTS
        self._changes = changes.build(config)
        self._goal_drive_floor = config.goal_drive_floor
        self._merge_rings = config.merge_rings and len(config.elevations()) > 1

    # Set-up that needs the model and data, done once per physics: the per-step code below
    # then reads raw MuJoCo arrays, because it runs on every control step of every episode.
    def _bind(self, physics: Physics) -> None:
        model, data = physics.model, physics.data
        ids = physics._ids()
        self._vision = OmniVision(
            model.ptr, body_exclude=ids["robot"],
            geom_groups=(GOAL_GROUP, OBSTACLE_GROUP), n_cells=self.config.n_cells,
            rays_per_cell=self.config.rays_per_cell, sensor_range=self.config.sensor_range,
            elevations_deg=self.config.elevations(), cell_value=self.config.cell_value,
            view_distance=self._changes.view_distance, cell_order=self._changes.cell_order)
        self._sensors = paths.sensor_frame(self.sensor_frame, self._vision, physics)
        self._drive = paths.drive(physics)
        self._contact_test = paths.contact_test(physics)
        self._reach = (self.config.reach_distance if self.config.reach_distance is not None
                       else self.config.goal_radius + physics.robot_radius())
        self._root_qpos = data.ptr.qpos[ids["qpos"]:ids["qpos"] + 7]
        self._goal_pos = data.ptr.mocap_pos[ids["goal_mocap"]]
        self._bound = (model.ptr, data.ptr)

    def _ensure_bound(self, physics):
        if self._vision is None or self._bound != (physics.model.ptr, physics.data.ptr):
            self._bind(physics)

    def sample_layout(self, physics: Physics) -> Layout:
        """A random start with no overlap of robot, goal and obstacle, from self.random."""
        cfg, rng = self.config, self.random
        r_robot, r_obs, gap = physics.robot_radius(), cfg.obstacle_radius, cfg.spawn_clearance
        goal = np.asarray(cfg.goal_position, dtype=float)
        robot_span = FIELD_HALF_SIZE - r_robot - gap
        obstacle_span = FIELD_HALF_SIZE - r_obs
        for _ in range(10_000):
            robot = rng.uniform(-robot_span, robot_span, size=2)
            heading = rng.uniform(-math.pi, math.pi)
            obstacle = rng.uniform(-obstacle_span, obstacle_span, size=2)
            if (np.hypot(*(robot - goal)) > self._reach + gap
                    and np.hypot(*(obstacle - goal)) > r_obs + cfg.goal_radius + gap
                    and np.hypot(*(robot - obstacle)) > r_obs + r_robot + gap):
                return Layout((float(robot[0]), float(robot[1])), float(heading),
                              (float(obstacle[0]), float(obstacle[1])))
        raise TaskError("could not place robot, goal and obstacle without overlap")

    def initialize_episode(self, physics: Physics) -> None:
        self._ensure_bound(physics)
        self.last_layout = self._path.start(self, physics)
        self._reached = False
        self._contact = False
        self._tipped = False
        super().initialize_episode(physics)

    def action_spec(self, physics):
        return specs.BoundedArray(shape=(2,), dtype=np.float64, minimum=[-ACTION_LIMIT] * 2,
                                  maximum=[ACTION_LIMIT] * 2, name="wheel_commands")

    def observation_spec(self, physics):
        n = self.config.n_cells * self.config.observed_rings()  # ring-major
        return collections.OrderedDict(
            # a lone far cell scaled up by goal_drive_floor can read up to the floor itself
            goal=specs.BoundedArray((n,), np.float64, 0.0,
                                    max(1.0, self.config.goal_drive_floor), name="goal"),
            obstacle=specs.BoundedArray((n,), np.float64, 0.0, 1.0, name="obstacle"))

    def before_step(self, action, physics: Physics) -> None:
        raw = np.asarray(action)
        if raw.dtype.kind not in "fiu":  # strings, bools, None and objects are no commands
            raise TaskError(f"action must be two numbers (left, right), got {action!r}")
        if raw.shape != (2,):
            raise TaskError(f"action must have shape (2,) (left, right), got shape {raw.shape}")
        left, right = raw.tolist()
        left, right = float(left), float(right)
        if not (math.isfinite(left) and math.isfinite(right)):
            raise TaskError(f"action must be finite, got [{left}, {right}]")
        # Out-of-range commands are clipped to the actor's output range, as documented.
        left = min(max(left, -ACTION_LIMIT), ACTION_LIMIT)
        right = min(max(right, -ACTION_LIMIT), ACTION_LIMIT)
        left, right = self._changes.act(left, right)
        self._drive.drive(physics.data.ctrl, left, right)

    def after_step(self, physics: Physics) -> None:
        self._ensure_bound(physics)
        x, y = self._root_qpos[0], self._root_qpos[1]
        goal = self._goal_pos
        # Same condition as Physics.goal_distance(), inlined.
        self._reached = math.hypot(x - goal[0], y - goal[1]) <= self._reach
        self._contact = self._contact_test.touching(x, y)
        self._tipped = self._path.tipped(self._root_qpos)

    @property
    def reached_goal(self) -> bool:
        return self._reached

    def step_facts(self) -> tuple:
        """(reached, touching an obstacle[, tipped over]) after the latest step:
        EPISODE_FACTS' values."""
        return self._path.step_facts(self._reached, self._contact, self._tipped)

    @property
    def time_limit_steps(self) -> int:
        return self.config.time_limit_steps

    # ------------------------------------------------------------------ the arena interface
    def arena(self, physics: Physics) -> Arena:
        gx, gy = self.config.goal_position
        return Arena(FIELD_HALF_SIZE, physics.robot_radius(), physics.goal_radius(),
                     physics.obstacle_radius(), (float(gx), float(gy)))

    def robot_pose(self, physics: Physics) -> np.ndarray:
        return physics.robot_pose()

    def layout_from_values(self, values) -> Layout:
        """Robot at (x, y) facing heading_deg degrees, obstacle at (ox, oy)."""
        x, y, heading_deg, ox, oy = layout_numbers(values, self.LAYOUT_VALUES, "reach_avoid")
        return Layout((x, y), math.radians(heading_deg), (ox, oy))

    def check_layout(self, layout: Layout, physics: Physics) -> None:
        """Robot and obstacle inside the walls and apart, else the physics starts in a collision."""
        half = FIELD_HALF_SIZE
        robot_r, obstacle_r = physics.robot_radius(), physics.obstacle_radius()
        for what, (x, y), radius in (("robot", layout.robot_xy, robot_r),
                                     ("obstacle", layout.obstacle_xy, obstacle_r)):
            if max(abs(x), abs(y)) > half - radius:
                raise TaskError(f"layout puts the {what} at ({x:g}, {y:g}), outside the field "
                                f"(|x|, |y| <= {half - radius:g})")
        gap = math.dist(layout.robot_xy, layout.obstacle_xy)
        if gap < robot_r + obstacle_r:
            raise TaskError(f"layout puts the robot inside the obstacle (centres {gap:.2f} apart)")

    def goal_cells(self, observation) -> np.ndarray:
        """The goal sensor's cells in an observation (optional beside ArenaTask: what
        ``scripts/goal_approach.py`` reports of the goal sensor)."""
        return np.asarray(observation["goal"])

    @property
    def touching_obstacle(self) -> bool:
        return self._contact

    def get_observation(self, physics: Physics):
        cells = self._sensors.read()  # a fresh array every step: scaled in place
        if self._merge_rings:  # cell k: the largest of the rings' cell-k values
            cells = cells.reshape(len(cells), -1, self.config.n_cells).max(axis=1)
        goal, obstacle = cells[0], cells[1]  # (indexing: unpacking an array costs 3 times as much)
        if self._goal_drive_floor > 0:
            raise_to_floor(goal, self._goal_drive_floor)
        goal, obstacle = self._changes.observe(goal, obstacle)
        return collections.OrderedDict(goal=goal, obstacle=obstacle)

    def get_reward(self, physics: Physics) -> float:
        if self._reached:
            return self.config.goal_reward
        return self.config.obstacle_penalty if self._contact else 0.0

    def get_termination(self, physics: Physics):
        return 0.0 if (self._reached or self._tipped) else None


def environment(task_class=None, random=None, environment_kwargs=None,
                **options) -> control.Environment:
    """A reach-avoid family environment: ``task_class`` (a ReachAvoid subclass, e.g. with
    other sensors; default ReachAvoid) in the arena, with ``options`` of ReachAvoidConfig."""
    config = ReachAvoidConfig.from_options(**options)
    physics = load_physics(config)
    task = (task_class or ReachAvoid)(config, random=random)
    task.model_files = dict(physics.model_files)
    n_sub_steps = round(config.control_timestep / physics.timestep())
    if n_sub_steps < 1 or abs(n_sub_steps * physics.timestep() - config.control_timestep) > 1e-9:
        raise TaskError(f"control_timestep {config.control_timestep} must be a multiple of the "
                        f"physics timestep {physics.timestep()}")
    # dm_control cuts when step_count >= time_limit / control_dt; half a step below the limit
    # keeps float rounding from adding or losing a step.
    time_limit = (config.time_limit_steps - 0.5) * config.control_timestep
    # legacy_step=False: plain mj_step substeps; the task reads the robot's pose from qpos,
    # which is current, so it needs no extra mj_step1 per control step.
    kwargs = dict(legacy_step=False, **(environment_kwargs or {}))
    return control.Environment(physics, task, time_limit=time_limit, n_sub_steps=n_sub_steps,
                               **kwargs)


@SUITE.add("benchmarking")
def reach_avoid(random=None, environment_kwargs=None, **options) -> control.Environment:
    """The paper's task; ``options`` are fields of ReachAvoidConfig."""
    return environment(ReachAvoid, random, environment_kwargs, **options)


reach_avoid.changed_defaults = changed_defaults  # read by tasks.changed_defaults
