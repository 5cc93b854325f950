"""Rooms: press a button to open a door, go through it, reach the goal in the last room.

The multi-room task of Shibata & Goto (RLDM 2017, "Difficulty in Emergence of 'Thinking'")
in MuJoCo (docs/rooms.md). Two 6 x 6 m rooms side by side (``rooms=3``: three), joined by
a doorway 1.6 m wide that a door closes (assets/scenes/rooms.xml). A button, a pad the robot
drives onto, lies in the first room; pressing it (the robot's centre within ``press_radius``
of the pad's) slides the door away, ``DOOR_SPEED`` metres a control step, into the wall. With
three rooms a second button in room 2 opens the second door. The goal is a disc in the last
room. The robot's start and the buttons' places are drawn every episode from the task's
``random`` (`RoomsLayout`; ``--layout X Y HEADING_DEG BX BY``).

Observation: three omnidirectional sensors of ``n_cells`` cells (tasks.vision, the paper's
kind), each seeing one geom group: ``goal`` (group 4), ``button`` (group 5), ``walls``
(group 1: walls and doors). Action: two wheel commands in [-0.5, 0.5], as reach_avoid's.
Reward: ``goal_reward`` on reaching the goal (the episode ends, discount 0),
``button_reward`` on the step a button is first pressed, ``wall_penalty`` on each step the
robot touches a wall or a closed door; 0 otherwise.

``memory=True`` hides the press from every sensor: the doors leave the wall sensor's group
(they still block the robot and show in renders), and a sensor-only panel in each doorway
reads as wall whether the door is open or not; the button looks the same before and after.
The observation is then a function of the robot's pose and the buttons' places alone, so
only the policy's own state can hold "the door is open now" (docs/rooms.md: the bound).

Nothing in chaos_mj names this task: it is found by its ``SUITE`` and read through
chaos_mj.tasks.base (facts, layouts, robot pose).
"""

from __future__ import annotations

import collections
import math
from typing import NamedTuple

import mujoco as mj
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.utils import containers
from dm_env import specs

from chaos_mj import assets
from chaos_mj.tasks import contract, paths, variants
from chaos_mj.tasks.arena import compose, heading_of, model_files, site_position
from chaos_mj.tasks.base import ChaosTask, Fact, layout_numbers
from chaos_mj.tasks.errors import TaskError
from chaos_mj.tasks.vision import OmniVision

SUITE = containers.TaggedTasks()

SCENE = assets.SCENES_DIR / "rooms.xml"
WALL_GROUP, GOAL_GROUP, BUTTON_GROUP = 1, 4, 5
UNSEEN_GROUP = 2
"""Where the memory variant puts the doors: rendered, seen by no sensor."""
ROOM = 6.0
"""Each room's inner size (m); room k (1-based) spans x in [ROOM (k - 2), ROOM (k - 1)]."""
HALF_WIDTH = 3.0
"""The walls' inner faces at y = +-HALF_WIDTH."""
DOOR_OPEN = 1.6
"""How far (m, +y) a door slides to clear its doorway."""
DOOR_SPEED = 0.4
"""Metres a door moves per control step once open: 4 steps (0.8 s) from closed to open."""
WALL_HALF_THICKNESS = 0.1
PRESSED_RGBA = (0.3, 0.3, 0.3, 1.0)
"""A pressed pad turns grey in renders (no sensor sees the pads)."""
CONTROL_TIMESTEP = 0.2
ACTION_LIMIT = paths.ACTION_LIMIT


class RoomsLayout(NamedTuple):
    """Where an episode starts: the robot (position, heading in radians) and the buttons."""

    robot_xy: tuple[float, float]
    heading: float
    buttons: tuple[tuple[float, float], ...]
    """One place per door: button k in room k."""


DEFAULTS = dict(rooms=2, memory=False, goal_reward=0.8, button_reward=0.0, wall_penalty=0.0,
                press_radius=0.5, goal_radius=0.6, time_limit_steps=1000, n_cells=72,
                rays_per_cell=3, sensor_range=20.0, wall_range=None, spawn_clearance=0.2,
                robot="two_wheeled")
"""The options and their defaults (docs/rooms.md says what each does)."""


class Options(collections.namedtuple("Options", DEFAULTS, defaults=DEFAULTS.values())):
    """The task's options, checked (`checked`)."""

    @classmethod
    def checked(cls, **options) -> "Options":
        unknown = sorted(set(options) - set(cls._fields))
        if unknown:
            raise TaskError(f"unknown rooms option(s) {', '.join(unknown)}; valid options: "
                            f"{', '.join(cls._fields)}")
        values = cls(**options)

        def fail(name, rule):
            raise TaskError(f"rooms option {name} must be {rule}, got {getattr(values, name)!r}")

        if not isinstance(values.rooms, int) or isinstance(values.rooms, bool) \
                or values.rooms not in (2, 3):
            fail("rooms", "2 or 3")
        if not isinstance(values.memory, bool):
            fail("memory", "true or false")
        for name in ("goal_reward", "button_reward", "wall_penalty", "press_radius",
                     "goal_radius", "sensor_range", "spawn_clearance"):
            value = getattr(values, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                fail(name, "a finite number")
        for name in ("press_radius", "goal_radius", "sensor_range"):
            if getattr(values, name) <= 0:
                fail(name, "positive")
        wall_range = values.wall_range
        if wall_range is not None and (isinstance(wall_range, bool) or not isinstance(
                wall_range, (int, float)) or not math.isfinite(wall_range) or wall_range <= 0):
            fail("wall_range", "a positive number or null (the sensor_range)")
        if not 0 <= values.spawn_clearance <= 1:
            fail("spawn_clearance", "within [0, 1]")
        for name, top in (("time_limit_steps", 1_000_000), ("n_cells", 3600),
                          ("rays_per_cell", 100)):
            value = getattr(values, name)
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= top:
                fail(name, f"an integer in [1, {top}]")
        return values


def _delete(spec, kind: str, names) -> None:
    for name in names:
        spec.delete(getattr(spec, kind)(name))


def goal_xy(rooms: int) -> tuple[float, float]:
    """The goal's centre: 1.5 m past the middle of the last room."""
    return (ROOM * (rooms - 1.5) + 1.5, 0.0)


def build_physics(options: Options) -> dm_mujoco.Physics:
    """The scene with the robot in its slot, cut to ``options.rooms`` rooms, the doors in
    the memory variant moved out of the wall sensor's group; the robot contract checked."""
    robot_file = variants.resolve_robot(options.robot)
    spec = compose(robot_file, SCENE)
    if options.rooms == 2:
        _delete(spec, "body", ("room3", "door_2", "button_2"))
    else:
        _delete(spec, "geom", ("wall_east_2",))
    if options.memory:
        for door in range(1, options.rooms):
            spec.geom(f"door_{door}").group = UNSEEN_GROUP
    else:
        _delete(spec, "geom", [f"door_panel_{k}" for k in range(1, options.rooms)])
    spec.geom("goal").size[0] = options.goal_radius
    # The goal's place is the model's own, so that every reset (mj_resetData puts a mocap
    # body back where the model has it) shows it where the task tests for it.
    spec.body("goal").pos = [*goal_xy(options.rooms), 0.0]
    # the top camera over the rooms in use, all of them in a 4:3 frame (fovy 60)
    spec.camera("top").pos = [ROOM * (options.rooms - 2) / 2, 0.0, 5.5 + 2.75 * options.rooms]
    files = model_files(spec, robot_file, SCENE)
    try:
        model = spec.compile()
    except Exception as exc:  # a robot file MuJoCo rejects: its last line names the line
        raise TaskError(f"cannot load the rooms model: {' '.join(str(exc).split())}") from None
    drive = contract.check_robot(model, robot_file)
    physics = dm_mujoco.Physics.from_model(wrapper.MjModel(model))
    physics.drive = drive
    physics.model_files = variants.digests(files)
    return physics


class Rooms(ChaosTask):
    """Press the button, pass the door, reach the goal (`chaos_mj.tasks.base.LayoutTask`)."""

    RENDER_GEOM_GROUPS = (GOAL_GROUP, BUTTON_GROUP)
    RENDER_CAMERAS = ("top", "follow")

    def __init__(self, options: Options, random=None):
        super().__init__(random=random)
        self.options = options
        self.time_limit_steps = options.time_limit_steps
        self.n_doors = options.rooms - 1
        suffixes = [""] + [f"_{k}" for k in range(2, self.n_doors + 1)]
        self.EPISODE_FACTS = (
            *(Fact(f"pressed{s}", counted=False, label=f"button{s.replace('_', ' ')} pressed")
              for s in suffixes),
            *(Fact(f"passed{s}", counted=False, label=f"through door{s.replace('_', ' ')}")
              for s in suffixes),
            Fact("reached", counted=False, label="goal reached", success=True),
            Fact("wall_steps", counted=True, label="touched a wall"))
        self.LAYOUT_VALUES = ("x", "y", "heading_deg",
                              *(f"b{k}{axis}" if k > 1 else f"b{axis}"
                                for k in range(1, self.n_doors + 1) for axis in "xy"))
        self.fixed_layout: RoomsLayout | None = None
        self.last_layout: RoomsLayout | None = None
        self._bound = None
        self._reached = self._on_wall = False
        self._newly_pressed = 0

    # ------------------------------------------------------------------ the model
    def _bind(self, physics) -> None:
        model, data = physics.model.ptr, physics.data.ptr

        def id_of(kind, name):
            return mj.mj_name2id(model, getattr(mj.mjtObj, f"mjOBJ_{kind}"), name)

        robot = id_of("BODY", "robot")
        root = model.jnt_qposadr[id_of("JOINT", "root")]
        self._root_qpos = data.qpos[root:root + 7]
        self._root_qvel = data.qvel[model.jnt_dofadr[id_of("JOINT", "root")]:][:6]
        self._sensor_offset = model.site_pos[id_of("SITE", "sensor")]
        self._origin = np.zeros(3)
        key = id_of("KEY", "home")
        self._home_z = float((model.key_qpos[key] if key >= 0 else model.qpos0)[root + 2])
        mocap = lambda name: model.body_mocapid[id_of("BODY", name)]  # noqa: E731
        self._doors = [mocap(f"door_{k}") for k in range(1, self.n_doors + 1)]
        self._door_x = [float(ROOM * (k - 1)) for k in range(1, self.n_doors + 1)]
        self._buttons = [mocap(f"button_{k}") for k in range(1, self.n_doors + 1)]
        self._pads = [id_of("GEOM", f"pad_{k}") for k in range(1, self.n_doors + 1)]
        self._pad_rgba = model.geom_rgba[self._pads[0]].copy()
        self._goal_xy = np.array(goal_xy(self.n_doors + 1))  # the model's own (build_physics)
        robot_geoms = np.array([contract.in_subtree(model, g, robot) for g in range(model.ngeom)])
        self._robot_geoms = robot_geoms
        self._blocking = ~robot_geoms & (model.geom_contype > 0) & \
            (np.isin(model.geom_group, (WALL_GROUP, UNSEEN_GROUP)))
        rings = dict(n_cells=self.options.n_cells, rays_per_cell=self.options.rays_per_cell)
        wall_range = self.options.wall_range
        if wall_range is None or wall_range == self.options.sensor_range:
            self._vision = OmniVision(model, body_exclude=robot,
                                      geom_groups=(GOAL_GROUP, BUTTON_GROUP, WALL_GROUP),
                                      sensor_range=self.options.sensor_range, **rings)
            self._wall_vision = None
        else:  # the wall ring on its own range, the others on the sensor's
            self._vision = OmniVision(model, body_exclude=robot,
                                      geom_groups=(GOAL_GROUP, BUTTON_GROUP),
                                      sensor_range=self.options.sensor_range, **rings)
            self._wall_vision = OmniVision(model, body_exclude=robot, geom_groups=(WALL_GROUP,),
                                           sensor_range=wall_range, **rings)
        self._drive = paths.drive(physics)
        self._radius = contract.robot_footprint(model, robot)
        self._bound = (model, data)

    def _ensure_bound(self, physics) -> None:
        if self._bound != (physics.model.ptr, physics.data.ptr):
            self._bind(physics)

    def robot_pose(self, physics) -> np.ndarray:
        """(x, y, heading) of the robot: videos' trail, ``look``, trajectories."""
        self._ensure_bound(physics)
        root = self._root_qpos
        return np.array([root[0], root[1], heading_of(root)])

    # ------------------------------------------------------------------ layouts
    def _room_span(self, room: int, margin: float) -> tuple[float, float, float]:
        """x low, x high, |y| high for a centre ``margin`` clear of room ``room``'s walls."""
        x0 = ROOM * (room - 2) + WALL_HALF_THICKNESS * (room > 1)
        x1 = ROOM * (room - 1) - WALL_HALF_THICKNESS
        return x0 + margin, x1 - margin, HALF_WIDTH - margin

    def _uniform_in(self, room: int, margin: float) -> tuple[float, float]:
        x0, x1, y1 = self._room_span(room, margin)
        return (float(self.random.uniform(x0, x1)), float(self.random.uniform(-y1, y1)))

    def sample_layout(self) -> RoomsLayout:
        """The robot anywhere in room 1 facing anywhere; button k anywhere in room k, button 1
        at least 1.5 m from the robot (so an episode never starts on it)."""
        gap = self.options.spawn_clearance
        robot_margin = self._radius + gap
        button_margin = max(self.options.press_radius, 0.5) + gap
        for _ in range(10_000):
            robot = self._uniform_in(1, robot_margin)
            heading = float(self.random.uniform(-math.pi, math.pi))
            buttons = tuple(self._uniform_in(k, button_margin)
                            for k in range(1, self.n_doors + 1))
            if math.dist(robot, buttons[0]) >= 1.5:
                return RoomsLayout(robot, heading, buttons)
        raise TaskError("could not place the robot and the button apart")  # pragma: no cover

    def layout_from_values(self, values) -> RoomsLayout:
        """X Y HEADING_DEG BX BY [B2X B2Y]: the robot, its heading in degrees, the buttons."""
        x, y, heading_deg, *rest = layout_numbers(values, self.LAYOUT_VALUES, "rooms")
        buttons = tuple((rest[i], rest[i + 1]) for i in range(0, len(rest), 2))
        return RoomsLayout((x, y), math.radians(heading_deg), buttons)

    def check_layout(self, layout: RoomsLayout, physics) -> None:
        """The robot inside room 1 and each button inside its room, else TaskError."""
        self._ensure_bound(physics)
        places = [("robot", 1, layout.robot_xy, self._radius)]
        places += [(f"button {k}", k, xy, 0.5) for k, xy in enumerate(layout.buttons, 1)]
        for what, room, (x, y), margin in places:
            x0, x1, y1 = self._room_span(room, margin)
            if not (x0 <= x <= x1 and abs(y) <= y1):
                raise TaskError(f"layout puts the {what} at ({x:g}, {y:g}), outside room {room} "
                                f"(x in [{x0:g}, {x1:g}], |y| <= {y1:g})")

    def analysis_layouts(self, physics) -> list[RoomsLayout]:
        """16 fixed layouts: the robot at 2 places of room 1 facing 2 ways, the button at 4."""
        self._ensure_bound(physics)
        later = tuple((ROOM * (k - 1.5), 1.5) for k in range(2, self.n_doors + 1))
        return [RoomsLayout((-4.5, y), math.radians(heading), ((bx, by), *later))
                for y in (-1.5, 1.5) for heading in (0, 180)
                for bx, by in ((-4.5, 1.5 * (1 if y < 0 else -1)), (-1.5, -1.5), (-1.5, 1.5),
                               (-3.0, 0.0))]

    # ------------------------------------------------------------------ an episode
    def initialize_episode(self, physics) -> None:
        self._ensure_bound(physics)
        layout = self.fixed_layout if self.fixed_layout is not None else self.sample_layout()
        self.last_layout = layout
        data = physics.data.ptr
        (x, y), half = layout.robot_xy, 0.5 * layout.heading
        self._root_qpos[:] = (x, y, self._home_z, math.cos(half), 0.0, 0.0, math.sin(half))
        self._root_qvel[:] = 0.0
        for door, door_x in zip(self._doors, self._door_x):
            data.mocap_pos[door] = (door_x, 0.0, 0.0)
        for button, pad, (bx, by) in zip(self._buttons, self._pads, layout.buttons):
            data.mocap_pos[button] = (bx, by, 0.0)
            physics.model.ptr.geom_rgba[pad] = self._pad_rgba
        mj.mj_forward(physics.model.ptr, data)
        self._reached = self._on_wall = False
        self._newly_pressed = 0
        # Not dm_control's initialize_episode: it calls after_step, which could press a
        # button before the first step.

    def door_offsets(self, physics) -> np.ndarray:
        """How far (m) each door has slid from closed: > 0 once its button was pressed."""
        self._ensure_bound(physics)
        return np.array([physics.data.mocap_pos[door, 1] for door in self._doors])

    def before_step(self, action, physics) -> None:
        raw = np.asarray(action)
        if raw.dtype.kind not in "fiu" or raw.shape != (2,) or not np.all(np.isfinite(raw)):
            raise TaskError(f"action must be two finite numbers (left, right), got {action!r}")
        left, right = np.clip(raw.astype(float), -ACTION_LIMIT, ACTION_LIMIT).tolist()
        self._drive.drive(physics.data.ctrl, left, right)

    def after_step(self, physics) -> None:
        """Buttons pressed now start their doors; doors on their way slide on."""
        self._ensure_bound(physics)
        data = physics.data.ptr
        x, y = self._root_qpos[0], self._root_qpos[1]
        self._newly_pressed = 0
        moved = False
        for door, button, pad in zip(self._doors, self._buttons, self._pads):
            offset = data.mocap_pos[door, 1]
            moved = moved or 0 < offset < DOOR_OPEN
            bx, by = data.mocap_pos[button, :2]
            if offset == 0 and math.hypot(x - bx, y - by) <= self.options.press_radius:
                self._newly_pressed += 1
                physics.model.ptr.geom_rgba[pad] = PRESSED_RGBA
                data.mocap_pos[door, 1] = DOOR_SPEED
                moved = True
            elif offset > 0:
                data.mocap_pos[door, 1] = min(DOOR_OPEN, offset + DOOR_SPEED)
        if moved:  # the door where it now is for the sensors and a render of this step
            mj.mj_kinematics(physics.model.ptr, data)
        gx, gy = self._goal_xy
        self._reached = math.hypot(x - gx, y - gy) <= self.options.goal_radius + self._radius
        self._on_wall = self._touching_wall(data)

    def _touching_wall(self, data) -> bool:
        n = data.ncon
        if n == 0:
            return False
        pairs = data.contact.geom[:n]
        robot, blocking = self._robot_geoms, self._blocking
        hits = ((robot[pairs[:, 0]] & blocking[pairs[:, 1]])
                | (robot[pairs[:, 1]] & blocking[pairs[:, 0]]))
        return bool(hits.any())

    def step_facts(self) -> tuple:
        """(pressed[, pressed_2], passed[, passed_2], reached, touching a wall): pressed from
        the doors' place, passed from the robot's (beyond door k's wall now)."""
        if self._bound is None:
            return (False,) * (2 * self.n_doors + 2)
        data = self._bound[1]
        pressed = tuple(bool(data.mocap_pos[door, 1] > 0) for door in self._doors)
        x = self._root_qpos[0]
        passed = tuple(bool(x > door_x + WALL_HALF_THICKNESS) for door_x in self._door_x)
        return (*pressed, *passed, self._reached, self._on_wall)

    # ------------------------------------------------------------------ what dm_control asks
    def action_spec(self, physics):
        return specs.BoundedArray((2,), np.float64, [-ACTION_LIMIT] * 2, [ACTION_LIMIT] * 2,
                                  name="wheel_commands")

    def observation_spec(self, physics):
        n = self.options.n_cells
        return collections.OrderedDict(
            (name, specs.BoundedArray((n,), np.float64, 0.0, 1.0, name=name))
            for name in ("goal", "button", "walls"))

    def get_observation(self, physics):
        self._ensure_bound(physics)
        root = self._root_qpos
        origin = site_position(root, self._sensor_offset, self._origin)
        heading = heading_of(root)
        cells = self._vision.read(physics.data.ptr, origin, heading)
        walls = (cells[2] if self._wall_vision is None
                 else self._wall_vision.read(physics.data.ptr, origin, heading)[0])
        return collections.OrderedDict(goal=cells[0], button=cells[1], walls=walls)

    def get_reward(self, physics) -> float:
        if self._reached:
            return self.options.goal_reward
        reward = self.options.button_reward * self._newly_pressed
        return reward + (self.options.wall_penalty if self._on_wall else 0.0)

    def get_termination(self, physics):
        return 0.0 if self._reached else None


@SUITE.add("benchmarking")
def rooms(random=None, environment_kwargs=None, **options) -> control.Environment:
    """The rooms task; ``options``: rooms, memory, goal_reward, button_reward, wall_penalty,
    press_radius, goal_radius, time_limit_steps, n_cells, rays_per_cell, sensor_range,
    wall_range, spawn_clearance, robot (docs/rooms.md)."""
    values = Options.checked(**options)
    physics = build_physics(values)
    task = Rooms(values, random=random)
    task.model_files = dict(physics.model_files)
    n_sub_steps = round(CONTROL_TIMESTEP / physics.timestep())
    # half a step under the limit: float rounding neither adds nor drops a step (docs/tasks.md)
    time_limit = (values.time_limit_steps - 0.5) * CONTROL_TIMESTEP
    kwargs = dict(legacy_step=False, **(environment_kwargs or {}))
    return control.Environment(physics, task, time_limit=time_limit, n_sub_steps=n_sub_steps,
                               **kwargs)
