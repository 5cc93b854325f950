"""The reach-avoid arena as MuJoCo physics: the model built from the scene and a robot file,
the robot contract checked at load, and named accessors (dm_control's Physics pattern)."""

from __future__ import annotations

import math
from pathlib import Path
from xml.etree import ElementTree

import mujoco as mj
import numpy as np
from dm_control import mujoco

from chaos_mj import assets
from chaos_mj.tasks.base import Layout
from chaos_mj.tasks.errors import TaskError

GOAL_GROUP = 4
OBSTACLE_GROUP = 5
CONTACT_TOLERANCE = 1e-3  # metres of gap still counted as touching the obstacle


def heading_of(root_qpos) -> float:
    """Yaw of a free joint's x axis from its qpos (x, y, z, qw, qx, qy, qz)."""
    _, _, _, w, x, y, z = root_qpos
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def site_position(root_qpos, local_pos, out: np.ndarray) -> np.ndarray:
    """World position of a point given in the frame of a free joint's body."""
    mj.mju_rotVecQuat(out, local_pos, root_qpos[3:7])
    out += root_qpos[:3]
    return out


class Physics(mujoco.Physics):
    """Physics with named accessors for the reach-avoid arena and its robot.

    The robot's pose is read from its free joint's qpos, which is current after every
    step (xpos and friends lag one substep behind without dm_control's legacy stepping).
    """

    def _ids(self):
        # Cached on first use: Physics objects are built by from_xml_* classmethods.
        ids = getattr(self, "_cached_ids", None)
        if ids is None:
            m = self.model
            ids = dict(robot=m.name2id("robot", "body"), chassis=m.name2id("chassis", "geom"),
                       root=m.name2id("root", "joint"), goal=m.name2id("goal", "geom"),
                       obstacle=m.name2id("obstacle", "geom"), sensor=m.name2id("sensor", "site"),
                       goal_mocap=m.body_mocapid[m.name2id("goal", "body")],
                       obstacle_mocap=m.body_mocapid[m.name2id("obstacle", "body")])
            ids["qpos"] = m.jnt_qposadr[ids["root"]]
            ids["dof"] = m.jnt_dofadr[ids["root"]]
            self._cached_ids = ids
        return ids

    def _root(self) -> np.ndarray:
        """The free joint's qpos: x, y, z, qw, qx, qy, qz."""
        adr = self._ids()["qpos"]
        return self.data.qpos[adr:adr + 7]

    def robot_xy(self) -> np.ndarray:
        return self._root()[:2].copy()

    def robot_heading(self) -> float:
        """Yaw of the robot's x axis, radians counter-clockwise from the field's x axis."""
        return heading_of(self._root())

    def robot_pose(self) -> np.ndarray:
        """(x, y, heading) of the robot."""
        root = self._root()
        return np.array([root[0], root[1], self.robot_heading()])

    def sensor_position(self, out: np.ndarray | None = None) -> np.ndarray:
        """World position of the robot's sensor site, from the current qpos."""
        out = np.empty(3) if out is None else out
        return site_position(self._root(), self.model.site_pos[self._ids()["sensor"]], out)

    def robot_radius(self) -> float:
        return float(self.model.geom_size[self._ids()["chassis"], 0])

    def goal_xy(self) -> np.ndarray:
        return self.data.mocap_pos[self._ids()["goal_mocap"], :2].copy()

    def goal_radius(self) -> float:
        return float(self.model.geom_size[self._ids()["goal"], 0])

    def obstacle_xy(self) -> np.ndarray:
        return self.data.mocap_pos[self._ids()["obstacle_mocap"], :2].copy()

    def obstacle_radius(self) -> float:
        return float(self.model.geom_size[self._ids()["obstacle"], 0])

    def _distance_to_mocap(self, mocap: int) -> float:
        root = self._root()
        target = self.data.mocap_pos[mocap]
        return math.hypot(root[0] - target[0], root[1] - target[1])

    def goal_distance(self) -> float:
        """Distance between the robot's centre and the goal's centre."""
        return self._distance_to_mocap(self._ids()["goal_mocap"])

    def top_speed(self) -> float:
        """Ground speed (m/s) at a full command: the drive actuators' top wheel speed times
        their wheels' radius (the largest geom radius on each wheel joint's body)."""
        speeds = []
        for name in ("left", "right"):
            actuator = self.model.name2id(name, "actuator")
            wheel_body = self.model.jnt_bodyid[self.model.actuator_trnid[actuator, 0]]
            radius = max(self.model.geom_size[g, 0] for g in range(self.model.ngeom)
                         if self.model.geom_bodyid[g] == wheel_body)
            speeds.append(float(np.max(np.abs(self.model.actuator_ctrlrange[actuator]))) * radius)
        return min(speeds)

    def obstacle_contact(self) -> bool:
        """Whether the robot touches the obstacle: their discs meet (within 1 mm).

        Both are upright cylinders and the chassis is the robot's outermost geom (robot
        contract), so this is MuJoCo's contact condition without scanning the contact list.
        """
        reach = self.robot_radius() + self.obstacle_radius() + CONTACT_TOLERANCE
        return self._distance_to_mocap(self._ids()["obstacle_mocap"]) <= reach

    def set_layout(self, layout: Layout, goal_xy=None) -> None:
        """Place robot (at rest), obstacle and optionally goal. Call inside reset_context."""
        ids = self._ids()
        qpos, dof = ids["qpos"], ids["dof"]
        x, y = layout.robot_xy
        half = 0.5 * layout.heading
        self.data.qpos[qpos:qpos + 2] = x, y
        self.data.qpos[qpos + 3:qpos + 7] = math.cos(half), 0.0, 0.0, math.sin(half)
        self.data.qvel[dof:dof + 6] = 0.0
        ox, oy = layout.obstacle_xy
        self.data.mocap_pos[ids["obstacle_mocap"], :2] = ox, oy
        if goal_xy is not None:
            self.data.mocap_pos[ids["goal_mocap"], :2] = goal_xy


def load_physics(config) -> Physics:
    """The arena with the configured robot, goal and obstacle sizes compiled in.

    Sizes are written into the scene's MJCF before compiling: the compiled bounding volumes
    (used by collision and ray casting) would not follow a size changed in a compiled model.
    """
    robot = assets.DEFAULT_ROBOT_XML if config.robot_xml is None else Path(config.robot_xml)
    if not robot.is_file():
        raise TaskError(f"robot_xml {config.robot_xml!r} is not a file")
    scene = ElementTree.fromstring(assets.SCENE_XML.read_text())
    scene.find("include").set("file", robot.name)
    sizes = {"goal": config.goal_radius, "obstacle": config.obstacle_radius}
    for geom in scene.iter("geom"):
        if geom.get("name") in sizes:
            half_height = geom.get("size").split()[1]
            geom.set("size", f"{sizes[geom.get('name')]!r} {half_height}")
    try:
        physics = Physics.from_xml_string(ElementTree.tostring(scene, encoding="unicode"),
                                          assets={robot.name: robot.read_bytes()})
    except Exception as exc:  # MuJoCo's XML errors: several lines, the last names the line
        lines = [line.strip() for line in str(exc).strip().splitlines() if line.strip()]
        raise TaskError("cannot load the reach_avoid model: "
                        + ("; ".join(lines) if lines else type(exc).__name__)) from None
    _check_robot_contract(physics)
    return physics


def _check_robot_contract(physics: Physics) -> None:
    model = physics.model
    wanted = [("robot", "body"), ("root", "joint"), ("chassis", "geom"), ("sensor", "site"),
              ("left", "actuator"), ("right", "actuator")]
    missing = [f"{kind} '{name}'" for name, kind in wanted
               if mj.mj_name2id(model.ptr, getattr(mj.mjtObj, f"mjOBJ_{kind.upper()}"), name) < 0]
    if missing:
        raise TaskError("robot model breaks the robot contract (assets/two_wheeled.xml): "
                        f"missing {', '.join(missing)}")
    if model.jnt_type[model.name2id("root", "joint")] != 0:  # mjJNT_FREE
        raise TaskError("robot model breaks the robot contract: joint 'root' must be a free joint")
    robot = model.name2id("robot", "body")
    if model.site_bodyid[model.name2id("sensor", "site")] != robot:
        raise TaskError("robot model breaks the robot contract: site 'sensor' must be on body 'robot'")
    for geom in range(model.ngeom):
        if model.geom_group[geom] in (GOAL_GROUP, OBSTACLE_GROUP) and _in_subtree(model, geom, robot):
            raise TaskError(f"robot geom {model.id2name(geom, 'geom')!r} is in geom group "
                            f"{model.geom_group[geom]}, which is reserved for goal/obstacle")


def _in_subtree(model, geom: int, root_body: int) -> bool:
    body = model.geom_bodyid[geom]
    while body > 0:
        if body == root_body:
            return True
        body = model.body_parentid[body]
    return False
