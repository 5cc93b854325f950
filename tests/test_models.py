"""Model tests of every shipped robot and scene (MuJoCo Menagerie's model_test.py): each
compiles, steps without MuJoCo warnings, moves as its README says, spawns free of collisions,
sees the goal wherever a line of sight exists, and the contract check rejects a broken copy."""

import re
import shutil

import mujoco
import numpy as np
import pytest

from chaos_mj import assets, tasks
from chaos_mj.experiments.kinematics import measure
from chaos_mj.tasks import variants
from chaos_mj.tasks.contract import FLOOR_GROUP, GOAL_GROUP

ROBOTS = variants.robot_names()
SCENES = variants.scene_names()


def readme_numbers(robot: str) -> dict:
    text = (assets.ROBOTS_DIR / robot / "README.md").read_text()
    return {key: float(value) for key, value in re.findall(r"^- (\w+): ([0-9.]+)", text, re.M)}


def random_steps(env, steps=1000, seed=0):
    rng = np.random.default_rng(seed)
    env.reset()
    for _ in range(steps):
        if env.step(rng.uniform(-0.5, 0.5, 2)).last():
            env.reset()
    return env.physics.data.warning.number.copy()


def test_all_shipped_variants_are_listed():
    assert {"two_wheeled", "four_wheeled"} <= set(ROBOTS)
    assert {"arena", "terrain", "heights"} <= set(SCENES)


@pytest.mark.parametrize("robot", ROBOTS)
def test_robot_compiles_and_steps_without_warnings(robot):
    env = tasks.load("reach_avoid", seed=0, robot=robot)
    assert not random_steps(env).any(), "MuJoCo warnings during 1000 random steps"


@pytest.mark.parametrize("robot", ROBOTS)
def test_robot_moves_as_its_readme_says(robot):
    want = readme_numbers(robot)
    got = measure(robot)
    assert got["speed"] == pytest.approx(want["straight_speed"], rel=0.10)
    assert got["turn_rate"] == pytest.approx(want["turn_rate"], rel=0.10)
    env = tasks.load("reach_avoid", robot=robot)
    assert env.physics.robot_radius() == pytest.approx(want["footprint_radius"], abs=5e-4)
    assert env.physics.sensor_height == pytest.approx(want["sensor_height"], abs=5e-4)


@pytest.mark.parametrize("robot", ROBOTS)
def test_contract_rejects_a_broken_copy_of_the_robot(robot, tmp_path):
    folder = tmp_path / robot
    shutil.copytree(assets.ROBOTS_DIR / robot, folder)
    xml = folder / f"{robot}.xml"
    tasks.load("reach_avoid", robot=str(xml))  # the copy itself is fine (meshes included)
    text = xml.read_text()
    xml.write_text(re.sub(r"<velocity name=\"(\w+)\"", r'<velocity name="\1" ctrllimited="false"',
                          text, count=1))
    with pytest.raises(tasks.TaskError, match="breaks the robot contract: actuator .* needs a ctrlrange"):
        tasks.load("reach_avoid", robot=str(xml))


def _collides(physics) -> bool:
    """A robot geom penetrating a scene geom, or touching anything but the terrain."""
    m, d = physics.model.ptr, physics.data.ptr
    robot = physics._robot_geom_mask()
    for c in d.contact[:d.ncon]:
        g1, g2 = c.geom
        if robot[g1] == robot[g2]:
            continue
        other = g2 if robot[g1] else g1
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, other) or ""
        terrain = m.geom_group[other] == FLOOR_GROUP and not name.startswith("wall")
        if c.dist < -1e-4 or not terrain:
            return True
    return False


@pytest.mark.parametrize("scene", SCENES)
def test_scene_compiles_and_steps_without_warnings(scene):
    env = tasks.load("reach_avoid", seed=1, scene=scene)
    assert not random_steps(env).any(), "MuJoCo warnings during 1000 random steps"


@pytest.mark.parametrize("scene", SCENES)
def test_1000_resets_never_spawn_in_collision(scene):
    env = tasks.load("reach_avoid", seed=2, scene=scene)
    for _ in range(1000):
        env.reset()
        assert not _collides(env.physics), env.task.last_layout


@pytest.mark.parametrize("scene", SCENES)
def test_goal_is_seen_wherever_a_line_of_sight_exists(scene):
    env = tasks.load("reach_avoid", seed=3, scene=scene)
    p = env.physics
    m, d = p.model.ptr, p.data.ptr
    terrain = np.zeros(mujoco.mjNGROUP, np.uint8)
    terrain[FLOOR_GROUP] = 1
    goal_geom = m.geom("goal").id
    seen = 0
    for _ in range(200):
        ts = env.reset()
        origin = p.sensor_position()
        target = d.geom_xpos[goal_geom].copy()
        target[2] = np.clip(origin[2], target[2] - m.geom_size[goal_geom, 1] + 1e-3,
                            target[2] + m.geom_size[goal_geom, 1] - 1e-3)
        ray = target - origin
        distance = np.linalg.norm(ray)
        hit = mujoco.mj_ray(m, d, origin, ray / distance, terrain, 1, m.body("robot").id,
                            np.zeros(1, np.int32))
        if hit < 0 or hit > distance:  # nothing of the terrain in between
            seen += 1
            assert ts.observation["goal"].max() > 0, env.task.last_layout
    assert seen > 100


@pytest.mark.parametrize("scene", SCENES)
def test_contract_rejects_a_broken_copy_of_the_scene(scene, tmp_path):
    broken = tmp_path / f"{scene}.xml"
    text = (assets.SCENES_DIR / f"{scene}.xml").read_text()
    broken.write_text(text.replace('contype="2" conaffinity="0" material="obstacle"',
                                   'contype="0" conaffinity="0" material="obstacle"'))
    with pytest.raises(tasks.TaskError, match="cannot touch the robot"):
        tasks.load("reach_avoid", scene=str(broken))
    broken.write_text(text.replace('<include file="two_wheeled.xml"/>', ""))
    with pytest.raises(tasks.TaskError, match="exactly one <include>"):
        tasks.load("reach_avoid", scene=str(broken))
    assert GOAL_GROUP == 4
