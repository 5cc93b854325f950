"""The options of the reach-avoid task (`ReachAvoidConfig`), validated on construction."""

from __future__ import annotations

import dataclasses
import math

from chaos_mj.tasks import variants
from chaos_mj.tasks.errors import TaskError
from chaos_mj.tasks.vision import CELL_VALUES

FIELD_HALF_SIZE = 10.0  # walls' inner faces, fixed by the scene contract (docs/variants.md)


@dataclasses.dataclass(frozen=True)
class ReachAvoidConfig:
    """Options of the reach-avoid task; each is a keyword of ``tasks.load("reach_avoid")``."""

    goal_reward: float = 0.8
    """Reward on the step the robot comes into the goal area (the episode ends)."""
    obstacle_penalty: float = -0.1
    """Reward on each step the robot touches the obstacle (a small negative number)."""
    goal_position: tuple[float, float] = (0.0, 8.0)
    """Centre of the goal disc, in the field frame."""
    goal_radius: float = 1.0
    """Radius of the goal disc."""
    obstacle_radius: float = 1.5
    """Radius of the obstacle cylinder."""
    reach_distance: float | None = None
    """Robot-centre-to-goal-centre distance that counts as reaching the goal; None means
    goal_radius + robot radius, i.e. the robot's disc touches the goal disc."""
    time_limit_steps: int = 1000
    """Control steps before an episode is cut (discount 1 at the cut)."""
    control_timestep: float = 0.2
    """Seconds of simulated time per control step (10 physics steps of 0.02 s). The robot's
    wheels reach a new command within one step (README "The task")."""
    n_cells: int = 72
    """Cells per visual sensor (360 / n_cells degrees each)."""
    rays_per_cell: int = 3
    """Rays cast across each cell; 3 keeps rays 1.67 degrees apart, so a goal of radius 1
    seen from the far corner (about 4 degrees wide) is never missed."""
    sensor_range: float = 30.0
    """Distance at which a cell's closeness falls to 0 (longer than the field's diagonal);
    nothing farther is seen, whatever ``cell_value``."""
    cell_value: str = "closeness"
    """What a visual cell reads. "closeness": the mean over its rays of 1 - d / sensor_range
    (0 on a miss), so a far goal is both small and dim. "coverage": the fraction of its rays
    that hit, so distance shows only as angular size."""
    goal_drive_floor: float = 6.0
    """If > 0, a goal sensor whose cells sum to less than this is scaled up to sum to it
    (cells at 0 stay 0, the lit ones keep their proportions). A far goal lights 2 cells, partly,
    at about 0.3 each (sum 0.6 beyond 16 m, against 8 within 4 m), too little to steer a learned
    policy, which wanders there (``scripts/goal_approach.py``); with a floor of 6 it drives
    both networks as a goal about 3.5 m away does (3: about 5.5 m), and a nearer goal reads
    as before.
    Distance still shows, as the goal's angular size. Only the goal sensor: a far obstacle
    should stay faint. Default 6 since issue 15 (ten seeds each: docs/learning_history.md, "A
    floor under the goal's drive" for 3, "A floor of 6 with the slower read-out" for 6); 0:
    the plain cells, as the paper's sensor and every run made before the floor."""
    spawn_clearance: float = 0.2
    """Extra free distance between robot, goal, obstacle and walls when placing them."""
    robot: str = "two_wheeled"
    """A shipped robot (``chaos-mj variants``: assets/robots/<name>/) or the path of a robot
    MJCF (or its folder) keeping the robot contract (docs/variants.md)."""
    scene: str = "arena"
    """A shipped scene (assets/scenes/<name>.xml) or the path of a scene MJCF keeping the
    scene contract (docs/variants.md). "arena" is the paper's flat field."""
    robot_xml: str | None = None
    """Older name of ``robot`` for a path (kept so earlier runs load); None: use ``robot``."""
    sensor_elevations: tuple[float, ...] = (0.0,)
    """Elevation (degrees, up positive) of each ring of rays per sensor, in the sensor's
    frame; the observation is len(sensor_elevations) x n_cells per sensor, ring-major
    (``merge_rings``: n_cells)."""
    merge_rings: bool = False
    """If True, each sensor's rings are folded into one: cell k reads the largest of its
    rings' cell-k values, the nearest thing seen at that bearing at any elevation (a 2.5-D
    scan), so the networks get one ring's n_cells inputs per sensor however many rings see.
    False: the rings side by side, ring-major."""
    sensor_frame: str | None = None
    """"heading": rays turn with the robot's heading only (horizontal rings; the paper's
    sensor, exact for the flat arena); "site": rays are cast in the sensor site's full 3-D
    frame, so a pitched or rolled robot sees in its own frame. None: "heading" for the
    default robot in the default scene, "site" for every other variant."""
    contact_test: str | None = None
    """"disc": the exact disc condition of the paper's arena (one upright cylinder obstacle,
    cylinder chassis; checked after the control step); "contacts": MuJoCo's contacts
    between any robot geom and any obstacle-group geom on any physics substep of the control
    step. None: "disc" for the default robot and scene, else "contacts"."""
    swap_wheels: bool = False
    """Environment change: the left command drives the right wheels and the right command
    the left ones, so a trained policy's turns go the wrong way (some learned policies shrug
    it off: docs/reproduction.md, "The environment change")."""
    reverse_left_wheel: bool = False
    """Environment change: the left command is negated (the left motor wired the other way
    round, after ``swap_wheels``), so a command to drive straight spins the robot and a
    command to turn drives it. Every command moves the robot differently, while the sensors,
    and so what the networks see, stay as they were (docs/reproduction.md, "The environment
    change": re-learned on more seeds than the flip, but the exponent does not rise)."""
    mirror_sensors: bool = False
    """Environment change: both sensors are mirrored left-right (cell k reads what cell
    -k mod n_cells sees, within each ring), so the goal on the left looks like the goal on the
    right and a trained policy turns away from it."""
    rotate_sensors: float = 0.0
    """Environment change: both sensors turned by this many degrees counter-clockwise on the
    robot (a multiple of 360 / n_cells), so cell k reads what cell k + rotate / cell width
    sees (after ``mirror_sensors``). 180 mounts them back to front: a trained policy that
    turns the goal ahead then drives away from it."""
    swap_sensors: bool = False
    """Environment change: the two sensors' cables swapped, so the goal's input reads the
    obstacle sensor and the obstacle's input the goal sensor (after ``goal_drive_floor``,
    which stays on the goal sensor: a fresh agent's task is the original with its inputs
    relabelled). A trained policy drives at the obstacle, where each touch is penalised."""
    fog_distance: float = 0.0
    """Environment change: if > 0, a fog hides everything farther than this from both
    sensors (a ray beyond it reads a miss); a nearer object reads as before, 1 - d /
    sensor_range. A trained policy, which always saw the goal, must search for it; once the
    goal is in sight, what it learned still holds. 0: no fog. At 5 m it is not re-learned:
    where nothing is seen the critic cannot tell places apart, and a fresh agent does as well
    (docs/reproduction.md, "Other changes on today's policies")."""
    tip_angle: float = 45.0
    """Tilt (degrees between the robot's z axis and the vertical: roll and pitch together)
    beyond which a variant's robot has tipped over: the episode ends (discount 0) and its
    ``tipped`` column is 1. The flat default arena has no such column."""

    @classmethod
    def from_options(cls, **options) -> "ReachAvoidConfig":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(options) - names)
        if unknown:
            raise TaskError(f"unknown reach_avoid option(s) {', '.join(unknown)}; "
                            f"valid options: {', '.join(sorted(names))}")
        config = cls(**options)
        config.validate()
        return config

    def validate(self) -> None:
        def number(name, positive=False, integer=False):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or (
                    integer and not isinstance(value, int)):
                kind = "an integer" if integer else "a number"
                raise TaskError(f"reach_avoid option {name} must be {kind}, got {value!r}")
            if not math.isfinite(value) or (positive and value <= 0):
                raise TaskError(f"reach_avoid option {name} must be "
                                f"{'positive and ' if positive else ''}finite, got {value!r}")

        for name in ("goal_reward", "obstacle_penalty"):
            number(name)
        for name in ("goal_radius", "obstacle_radius", "control_timestep", "sensor_range"):
            number(name, positive=True)
        for name in ("time_limit_steps", "n_cells", "rays_per_cell"):
            number(name, positive=True, integer=True)
        limits = {"control_timestep": 10.0, "time_limit_steps": 1_000_000, "n_cells": 3600,
                  "rays_per_cell": 100, "sensor_range": 1e4, "goal_radius": FIELD_HALF_SIZE}
        for name, limit in limits.items():  # beyond these the model or the arrays blow up
            if getattr(self, name) > limit:
                raise TaskError(f"reach_avoid option {name} must be <= {limit:g}, "
                                f"got {getattr(self, name)!r}")
        number("goal_drive_floor")
        if self.goal_drive_floor < 0:
            raise TaskError("reach_avoid option goal_drive_floor must be >= 0, "
                            f"got {self.goal_drive_floor!r}")
        number("spawn_clearance")
        if self.spawn_clearance < 0:
            raise TaskError("reach_avoid option spawn_clearance must be >= 0")
        if self.robot_xml is not None and not isinstance(self.robot_xml, str):
            raise TaskError(f"reach_avoid option robot_xml must be a path (a string), "
                            f"got {self.robot_xml!r}")
        try:
            rings = tuple(float(v) for v in self.sensor_elevations)
        except (TypeError, ValueError):
            rings = ()
        if not rings or len(rings) > 9 or not all(-89 <= v <= 89 for v in rings):
            raise TaskError("reach_avoid option sensor_elevations must be 1 to 9 angles in "
                            f"degrees within [-89, 89], got {self.sensor_elevations!r}")
        object.__setattr__(self, "sensor_elevations", rings)
        if self.cell_value not in CELL_VALUES:
            raise TaskError(f"reach_avoid option cell_value must be one of "
                            f"{', '.join(CELL_VALUES)}, got {self.cell_value!r}")
        for name, allowed in (("sensor_frame", ("heading", "site")),
                              ("contact_test", ("disc", "contacts"))):
            if getattr(self, name) not in (None, *allowed):
                raise TaskError(f"reach_avoid option {name} must be one of "
                                f"{', '.join(allowed)}, got {getattr(self, name)!r}")
        for name in ("merge_rings", "swap_wheels", "reverse_left_wheel", "mirror_sensors",
                     "swap_sensors"):
            if not isinstance(getattr(self, name), bool):
                raise TaskError(f"reach_avoid option {name} must be true or false, "
                                f"got {getattr(self, name)!r}")
        number("rotate_sensors")
        if abs(self.rotate_sensors) > 360 or not math.isclose(
                self.rotate_sensors * self.n_cells / 360, round(self.rotate_sensors
                                                                 * self.n_cells / 360),
                abs_tol=1e-9):
            raise TaskError(f"reach_avoid option rotate_sensors must be a multiple of the cell "
                            f"width {360 / self.n_cells:g} degrees within [-360, 360], "
                            f"got {self.rotate_sensors!r}")
        number("fog_distance")
        if self.fog_distance < 0:
            raise TaskError("reach_avoid option fog_distance must be >= 0 (0: no fog), "
                            f"got {self.fog_distance!r}")
        number("tip_angle", positive=True)
        self.robot_path()
        self.scene_path()
        if self.reach_distance is not None:
            number("reach_distance", positive=True)
        try:
            gx, gy = (float(v) for v in self.goal_position)
        except (TypeError, ValueError):
            raise TaskError(f"reach_avoid option goal_position must be two numbers, "
                            f"got {self.goal_position!r}") from None
        limit = FIELD_HALF_SIZE - self.goal_radius
        if not (abs(gx) <= limit and abs(gy) <= limit):
            raise TaskError(f"goal_position {self.goal_position!r} puts the goal outside the "
                            f"field (|x|, |y| <= {limit:g})")
        if self.obstacle_radius >= FIELD_HALF_SIZE / 2:
            raise TaskError(f"obstacle_radius {self.obstacle_radius!r} leaves no room in the field")
        # Room for the robot (radius <= 0.5 by the robot contract) and the obstacle with this
        # clearance on each side: past this no layout can be placed.
        if 2 * self.obstacle_radius + 4 * self.spawn_clearance + 1.0 > 2 * FIELD_HALF_SIZE:
            raise TaskError(f"reach_avoid option spawn_clearance {self.spawn_clearance!r} leaves "
                            "no room to place the robot and the obstacle in the field")


    def robot_path(self):
        """The robot MJCF, absolute (robot_xml wins when given)."""
        return variants.resolve_robot(self.robot_xml if self.robot_xml is not None else self.robot)

    def scene_path(self):
        return variants.resolve_scene(self.scene)

    def elevations(self) -> tuple[float, ...]:
        return tuple(self.sensor_elevations)

    def observed_rings(self) -> int:
        """Rings per sensor in the observation: 1 when ``merge_rings`` folds them."""
        return 1 if self.merge_rings else len(self.sensor_elevations)


# Options whose default has changed since runs were first recorded, each at the value that
# runs made before they recorded defaults used. A run records the defaults of these options
# when it is made (config.json "task_defaults"), and is rebuilt with the value it recorded,
# so a later change (goal_drive_floor 3 -> 6) leaves it as it was made; a run that recorded
# none for an option was made before its first change and is rebuilt with this value.
EARLIER_DEFAULTS = {"goal_drive_floor": 0.0}  # the plain goal sensor: before issue 15


def changed_defaults() -> dict:
    """option -> (the value of runs made before its default changed, its default now)."""
    return {name: (before, getattr(ReachAvoidConfig, name))
            for name, before in EARLIER_DEFAULTS.items()}
