"""Robot and scene variants: names and paths, the contracts, 3-D sensing, contacts, tipping,
and the model files a run records."""

import json
import math
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from chaos_mj import assets, tasks
from chaos_mj.cli import main
from chaos_mj.tasks import paths
from chaos_mj.tasks.base import Layout
from conftest import load_study

TWO = assets.DEFAULT_ROBOT_XML.read_text()


def robot_copy(tmp_path, old, new, name="robot.xml"):
    assert old in TWO, old
    path = tmp_path / name
    path.write_text(TWO.replace(old, new))
    return str(path)


def one_error_line(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("chaos-mj: error: "), err
    return err[0]


def test_variants_command_lists_robots_and_scenes(capsys):
    assert main(["variants"]) == 0
    out = capsys.readouterr().out.splitlines()
    robots, scenes = out.index("robots:"), out.index("scenes:")
    names = [line.split()[0] for line in out[robots + 1:scenes]]
    assert names == ["four_wheeled", "two_wheeled", "two_wheeled_rover"]
    assert [line.split()[0] for line in out[scenes + 1:]] == ["arena", "heights", "terrain"]
    assert all(line.startswith("  ") and len(line.split()) > 3 for line in out
               if line not in ("robots:", "scenes:"))


@pytest.mark.parametrize("flag, value", [("--robot", "six_wheeled"), ("--scene", "moon"),
                                         ("--robot", "/no/such/robot.xml")])
def test_unknown_variant_is_one_error_line(capsys, flag, value):
    line = one_error_line(capsys, ["look", flag, value, "--steps", "1"])
    assert value in line


@pytest.mark.parametrize("old, new, message", [
    ('<velocity name="left" joint="left_wheel" class="two_wheeled" kv="1.0"',
     '<motor name="left" joint="left_wheel" class="two_wheeled"', "must be a velocity actuator"),
    ('<joint name="left_wheel" class="wheel"/>', '<joint name="left_wheel" class="wheel" type="slide"/>',
     "must drive a hinge joint"),
    ('kv="1.0" ctrlrange="-10 10"', 'kv="1.0" ctrlrange="0 0"', "LOW < HIGH"),
    ('kv="1.0" ctrlrange="-10 10"', 'kv="1.0" ctrlrange="10 -10"', "LOW < HIGH"),
    ('<velocity name="right"', '<velocity name="rear"', "'rear' is neither left\\* nor right\\*"),
    ('<site name="sensor" pos="0 0 0.3"', '<site name="sensor" pos="0 0 0.9"', "never cross the goal"),
])
def test_contract_violations_give_one_clear_error(tmp_path, capsys, old, new, message):
    path = robot_copy(tmp_path, old, new)
    with pytest.raises(tasks.TaskError, match=message):
        tasks.load("reach_avoid", robot=path)
    one_error_line(capsys, ["look", "--robot", path, "--steps", "1"])


def test_a_high_sensor_with_a_downward_ring_sees_and_warns(tmp_path):
    path = robot_copy(tmp_path, '<site name="sensor" pos="0 0 0.3"', '<site name="sensor" pos="0 0 0.9"')
    with pytest.warns(UserWarning, match="only its downward rings"):
        env = tasks.load("reach_avoid", robot=path, sensor_elevations=[0, -15])
    env.task.fixed_layout = Layout((0.0, 5.0), math.pi / 2, (5.0, -5.0))
    ts = env.reset()
    assert ts.observation["goal"][:72].max() == 0 and ts.observation["goal"][72:].max() > 0


def test_missing_follow_camera_gets_a_stand_in(tmp_path):
    path = robot_copy(tmp_path, '<camera name="follow"', '<camera name="elsewhere"')
    env = tasks.load("reach_avoid", robot=path)
    assert env.physics.cameras_added == ("follow",)
    assert env.physics.model.name2id("follow", "camera") >= 0


def test_meshes_next_to_the_robot_load_from_any_directory(tmp_path, monkeypatch):
    folder = tmp_path / "mine"
    shutil.copytree(assets.ROBOTS_DIR / "four_wheeled", folder)
    (folder / "four_wheeled.xml").rename(folder / "mine.xml")
    monkeypatch.chdir(tmp_path / "..")
    env = tasks.load("reach_avoid", robot=str(folder))  # a Menagerie-style folder
    assert env.physics.model.nmesh == 1
    assert str(folder / "meshes" / "shell.obj") in env.task.model_files


def test_box_chassis_and_four_wheels_give_the_footprint_and_drive_all_wheels():
    env = tasks.load("reach_avoid", seed=0, robot="four_wheeled")
    p = env.physics
    assert p.robot_radius() == pytest.approx(math.hypot(0.15 + 0.1, 0.275 + 0.035), abs=1e-12)
    assert len(p.drive.left) == len(p.drive.right) == 2
    env.reset()
    env.step([0.5, -0.5])
    ctrl = p.data.ctrl
    np.testing.assert_allclose(ctrl[list(p.drive.left)], 10.0)
    np.testing.assert_allclose(ctrl[list(p.drive.right)], -10.0)


def test_default_task_keeps_the_paper_path():
    env = tasks.load("reach_avoid", seed=0)
    assert env.task.paper_arena and env.task.sensor_frame == "heading"
    assert env.physics.contact_test == "disc"
    assert [f.column for f in env.task.EPISODE_FACTS] == ["reached", "contact_steps"]
    ts = env.reset()
    assert ts.observation["goal"].shape == ts.observation["obstacle"].shape == (72,)


def mechanisms(env):
    """The task's code path and the three per-step mechanisms bound to its physics."""
    env.reset()
    task = env.task
    return (type(task._path), type(task._contact_test), type(task._drive),
            type(task._sensors))


def test_the_paper_arena_takes_the_arena_path_and_a_variant_the_variant_path():
    assert mechanisms(tasks.load("reach_avoid", seed=0)) == (
        paths.PaperArenaPath, paths.DiscContact, paths.PairDrive, paths.HeadingFrame)
    assert mechanisms(tasks.load("reach_avoid", seed=0, robot="four_wheeled", scene="terrain")) == (
        paths.VariantPath, paths.ScannedContacts, paths.GroupDrive, paths.SiteFrame)
    # a variant of the scene alone keeps the paper's robot, and so its pair drive
    assert mechanisms(tasks.load("reach_avoid", seed=0, scene="terrain")) == (
        paths.VariantPath, paths.ScannedContacts, paths.PairDrive, paths.SiteFrame)


def test_options_pick_the_other_mechanism_on_either_path():
    assert mechanisms(tasks.load("reach_avoid", seed=0, contact_test="contacts",
                                 sensor_frame="site")) == (
        paths.PaperArenaPath, paths.ScannedContacts, paths.PairDrive, paths.SiteFrame)
    assert mechanisms(tasks.load("reach_avoid", seed=0, robot="four_wheeled", scene="terrain",
                                 contact_test="disc", sensor_frame="heading")) == (
        paths.VariantPath, paths.DiscContact, paths.GroupDrive, paths.HeadingFrame)


def test_the_pair_drive_is_the_group_drive_without_its_loop():
    env = tasks.load("reach_avoid", seed=0)
    env.reset()
    pair, group = paths.PairDrive(env.physics), paths.GroupDrive(env.physics)
    fast, slow = np.zeros(env.physics.model.nu), np.zeros(env.physics.model.nu)
    for left, right in np.random.default_rng(0).uniform(-0.5, 0.5, size=(50, 2)):
        pair.drive(fast, left, right)
        group.drive(slow, left, right)
        assert np.array_equal(fast, slow) and fast.any()


def test_only_the_variant_path_tips_over():
    def root(tilt_deg):  # a free joint's qpos, rolled by tilt_deg about the x axis
        half = math.radians(tilt_deg) / 2
        return np.array([0.0, 0.0, 0.1, math.cos(half), math.sin(half), 0.0, 0.0])

    variant, paper = paths.VariantPath(tip_angle=45.0), paths.PaperArenaPath()
    assert not variant.tipped(root(40.0)) and variant.tipped(root(50.0))
    assert not paper.tipped(root(90.0))
    assert paper.step_facts(True, False, True) == (True, False)
    assert variant.step_facts(True, False, True) == (True, False, True)


def test_the_disc_contact_is_the_physics_disc_condition():
    env = tasks.load("reach_avoid", seed=0)
    contact = paths.DiscContact(env.physics)
    for gap in (-0.1, 0.0, 0.0009, 0.0011, 0.5):  # CONTACT_TOLERANCE is 1 mm
        reach = env.physics.robot_radius() + env.physics.obstacle_radius() + gap
        with env.physics.reset_context():
            env.physics.set_layout(Layout((0.0, 0.0), 0.0, (reach, 0.0)))
        assert contact.touching(0.0, 0.0) == env.physics.obstacle_contact() == (gap <= 1e-3), gap


def test_rays_are_cast_in_the_sensor_sites_frame():
    env = tasks.load("reach_avoid", seed=0, scene="terrain", sensor_elevations=[0, 15])
    env.reset()
    p = env.physics
    quat = np.array([math.cos(0.2), 0.0, math.sin(0.2), 0.0])  # pitched 0.4 rad
    p.data.qpos[3:7] = quat
    env.task.get_observation(p)
    xmat = np.zeros(9)
    mujoco.mju_quat2Mat(xmat, quat)
    vision = env.task._vision
    np.testing.assert_allclose(vision._vec, vision._local @ xmat.reshape(3, 3).T, atol=1e-12)
    assert vision.n_rays == 2 * 72 * 3


def test_heights_obstacles_are_told_apart_by_the_rings_and_all_count_as_contact():
    env = tasks.load("reach_avoid", seed=0, robot="four_wheeled", scene="heights",
                     sensor_elevations=[0, 15, -15])
    far = (8.5, -8.5)
    rings = {}
    # facing north towards each fixed obstacle's near face (about 0.5 m away for the block and
    # the bar, which lie end-on to the goal; 1.2 m for the pillar): the low block (-4, 2), the
    # bar (4, 2), the pillar (0, -3)
    starts = {"block": (-4.0, 0.9), "bar": (4.0, 1.3), "pillar": (0.0, -4.6)}
    for name, xy in starts.items():
        env.task.fixed_layout = Layout(xy, math.pi / 2, far)
        obstacle = env.reset().observation["obstacle"].reshape(3, 72)
        ahead = obstacle[:, [70, 71, 0, 1, 2]]  # cell 0 is on the heading
        rings[name] = tuple(bool(ahead[r].max() > 0) for r in range(3))
    assert rings == {"block": (False, False, True), "bar": (False, True, False),
                     "pillar": (True, True, True)}
    for xy in (starts["block"], starts["bar"]):  # driving into the block and under the bar
        env.task.fixed_layout = Layout(xy, math.pi / 2, far)
        env.reset()
        touched = False
        for _ in range(10):
            ts = env.step([0.5, 0.5])
            touched |= env.task.touching_obstacle
        assert touched and ts.reward is not None


def test_merged_rings_give_one_ring_that_sees_at_every_height():
    """merge_rings folds the three rings into one of 72 cells, each the largest of its rings'
    values: the block (seen only by the -15 degree ring) and the bar (only by +15) both show
    ahead, as in the stacked observation's maximum (goal_drive_floor 0: the floor scales the
    goal's cells after the folding)."""
    options = dict(seed=0, robot="four_wheeled", scene="heights", sensor_elevations=[0, 15, -15],
                   goal_drive_floor=0)
    stacked = tasks.load("reach_avoid", **options)
    merged = tasks.load("reach_avoid", merge_rings=True, **options)
    assert merged.observation_spec()["obstacle"].shape == (72,)
    for xy in ((-4.0, 0.9), (4.0, 1.3)):  # facing the block, then the bar
        for env in (stacked, merged):
            env.task.fixed_layout = Layout(xy, math.pi / 2, (8.5, -8.5))
        stacked.reset()
        assert merged.reset().observation["obstacle"][[70, 71, 0, 1, 2]].max() > 0
        for _ in range(5):
            rings = stacked.step([0.3, 0.5]).observation
            folded = merged.step([0.3, 0.5]).observation
            for name in ("goal", "obstacle"):
                np.testing.assert_array_equal(folded[name], rings[name].reshape(3, 72).max(0))


@pytest.mark.parametrize("x", [-6.0, 6.0])
def test_the_heights_block_and_bar_lie_end_on_to_the_goal(x):
    """From (-6, -4) and (6, -4) the straight line to the goal at (0, 8) crosses y = 2 at
    x = -3 and 3, inside the block's and the bar's old spans across the field (x -5.2..-2.8 and
    2.5..5.5), where a goal-seeking driver stopped against them on 33 of 100 layouts. End-on
    to the goal, they leave these lines clear."""
    env = tasks.load("reach_avoid", seed=0, robot="four_wheeled", scene="heights",
                     sensor_elevations=[0, 15, -15])
    env.task.fixed_layout = Layout((x, -4.0), math.atan2(12.0, -x), (8.5, -8.5))
    reached, steps, _, _ = load_study("terrain_reach").drive(env)
    assert reached, f"four_wheeled from ({x}, -4) stopped short of the goal"
    assert steps < 120


def test_tipping_over_ends_the_episode_with_a_flag():
    env = tasks.load("reach_avoid", seed=0, scene="terrain")
    assert env.task.EPISODE_FACTS[-1].column == "tipped"
    env.reset()
    env.physics.data.qpos[3:7] = [0.0, 1.0, 0.0, 0.0]  # upside down
    env.physics.data.qpos[2] = 1.0
    ts = env.step([0.0, 0.0])
    assert env.task.step_facts()[-1] is True or env.task.step_facts()[-1] == np.True_
    assert ts.last() and ts.discount == 0.0


def test_runs_record_model_files_and_refuse_changed_ones(tmp_path, capsys, monkeypatch):
    folder = tmp_path / "bot"
    folder.mkdir()
    (folder / "bot.xml").write_text(TWO)
    monkeypatch.chdir(tmp_path)
    run = tmp_path / "run"
    assert main(["train", "--quiet", "--robot", "bot/bot.xml", "--episodes", "2",
                 "--run-dir", str(run)]) == 0
    payload = json.loads((run / "config.json").read_text())
    assert payload["run"]["task_options"]["robot"] == str(folder / "bot.xml")
    assert set(payload["model_files"]) == {str(folder / "bot.xml"), str(assets.SCENE_XML)}
    (folder / "bot.xml").write_text(TWO.replace('kv="1.0" ctrlrange="-10 10"', 'kv="1.0" ctrlrange="-9 9"'))
    for argv in (["train", "--quiet", "--resume", str(run), "--episodes", "3"],
                 ["render", str(run), "--episodes", "1", "--max-steps", "2", "-o", "x.mp4"]):
        assert "model file(s) changed" in one_error_line(capsys, argv)
    assert main(["train", "--quiet", "--resume", str(run), "--episodes", "3",
                 "--allow-changed-model"]) == 0
    # Each session records the model it trained with: the changed robot from episode 3 on.
    sessions = json.loads((run / "timing.json").read_text())["sessions"]
    robot = str(folder / "bot.xml")
    assert [s["episodes_total"] for s in sessions] == [2, 3]
    assert sessions[0]["model_files"] == payload["model_files"]
    assert sessions[1]["model_files"][robot] == tasks.variants.sha256(folder / "bot.xml")
    assert sessions[1]["model_files"][robot] != payload["model_files"][robot]


def test_textures_next_to_the_robot_load_and_are_recorded(tmp_path, monkeypatch):
    import imageio.v3 as iio

    (tmp_path / "bot" / "textures").mkdir(parents=True)
    iio.imwrite(tmp_path / "bot" / "textures" / "t.png", np.full((8, 8, 3), 200, np.uint8))
    (tmp_path / "bot" / "bot.xml").write_text(TWO.replace(
        '<material name="chassis" rgba="0.15 0.35 0.85 1"/>',
        '<texture name="t" type="2d" file="textures/t.png"/><material name="chassis" texture="t"/>'))
    monkeypatch.chdir("/")
    env = tasks.load("reach_avoid", robot=str(tmp_path / "bot"))
    assert str(tmp_path / "bot" / "textures" / "t.png") in env.task.model_files


def test_default_cells_match_the_analytic_circle_intersection_to_1e_13():
    from test_reach_avoid import analytic_cells, with_floor

    env = tasks.load("reach_avoid", seed=5)
    floor = env.task.config.goal_drive_floor  # the default's floor under the goal cells
    rng = np.random.default_rng(5)
    p = env.physics
    for _ in range(100):
        ts = env.reset()
        for _ in range(3):
            origin, heading = p.sensor_position()[:2], p.robot_heading()
            np.testing.assert_allclose(ts.observation["goal"], with_floor(analytic_cells(
                origin, heading, p.goal_xy(), p.goal_radius()), floor), rtol=0, atol=1e-13)
            np.testing.assert_allclose(ts.observation["obstacle"], analytic_cells(
                origin, heading, p.obstacle_xy(), p.obstacle_radius()), rtol=0, atol=1e-13)
            ts = env.step(rng.uniform(-0.5, 0.5, 2))


@pytest.mark.parametrize("scene", ["terrain", str(assets.SCENES_DIR / "terrain.xml")])
def test_a_scene_given_as_the_robot_says_it_is_a_scene(capsys, scene):
    line = one_error_line(capsys, ["look", "--robot", scene, "--steps", "1"])
    assert "is a scene" in line and "Error opening file" not in line


def test_an_xml_syntax_error_names_the_robot_file_and_its_line(tmp_path, capsys):
    path = robot_copy(tmp_path, '</keyframe>', '</keyframes>')
    line = one_error_line(capsys, ["look", "--robot", path, "--steps", "1"])
    broken = next(n for n, text in enumerate(Path(path).read_text().splitlines(), 1)
                  if "</keyframes>" in text)
    assert path in line and f"line {broken}," in line and "include" not in line


@pytest.mark.parametrize("old, new, said", [
    ('<key name="home" qpos="0 0 0.1', '<key name="home" qpos="0 0 0.02', "keyframe 'home'"),
    ('<key name="home" qpos="0 0 0.1 1 0 0 0 0 0"/>', '', "no keyframe 'home'"),
])
def test_a_home_pose_below_the_floor_says_so_with_its_root_height(tmp_path, capsys, old, new, said):
    path = robot_copy(tmp_path, old, new)
    if not new:  # neither a keyframe nor a root height: the body sits at the origin
        Path(path).write_text(Path(path).read_text().replace(
            '<body name="robot" pos="0 0 0.1"', '<body name="robot" pos="0 0 0"'))
    line = one_error_line(capsys, ["look", "--robot", path, "--steps", "1"])
    height = "0.020" if new else "0.000"
    assert "does not rest on the floor" in line and f"root height {height} m" in line
    assert said in line and "set the root height to 0.100 m" in line and "1000 tries" not in line


def test_the_motor_actuator_message_is_a_whole_sentence(tmp_path, capsys):
    path = robot_copy(tmp_path, '<velocity name="left" joint="left_wheel" class="two_wheeled" kv="1.0"',
                      '<motor name="left" joint="left_wheel" class="two_wheeled"')
    line = one_error_line(capsys, ["look", "--robot", path, "--steps", "1"])
    assert line.endswith("does not drive its wheel at the commanded speed.")


def test_the_follow_stand_in_is_farther_from_a_larger_robot_in_proportion(tmp_path):
    four = (assets.ROBOTS_DIR / "four_wheeled" / "four_wheeled.xml").read_text()
    (tmp_path / "four").mkdir()
    shutil.copytree(assets.ROBOTS_DIR / "four_wheeled" / "meshes", tmp_path / "four" / "meshes")
    (tmp_path / "four" / "four.xml").write_text(four.replace('<camera name="follow"', '<camera name="other"'))
    two = robot_copy(tmp_path, '<camera name="follow"', '<camera name="other"')
    distances, radii = [], []
    for robot in (two, str(tmp_path / "four" / "four.xml")):
        physics = tasks.load("reach_avoid", robot=robot).physics
        assert "follow" in physics.cameras_added
        distances.append(np.linalg.norm(physics.model.cam_pos[physics.model.name2id("follow", "camera")]))
        radii.append(physics.robot_radius())
    assert radii[0] > radii[1] * 1.2  # the two-wheeler is the larger one
    assert distances[0] / distances[1] == pytest.approx(radii[0] / radii[1], rel=1e-6)
    assert distances[0] < 5  # a 1 m robot is no speck: about a quarter of the frame


@pytest.mark.parametrize("robot, scene", [("four_wheeled", "heights"), ("two_wheeled", "terrain")])
def test_skipping_the_scan_out_of_reach_keeps_every_contact_and_state(robot, scene):
    """A control step with every obstacle out of the robot's reach runs as one mj_step call;
    the facts and states are those of scanning every substep, contacts included."""
    runs = []
    for scan_always in (False, True):
        env = tasks.load("reach_avoid", seed=5, robot=robot, scene=scene)
        if scan_always:  # no bounding spheres: every substep scanned, as before
            env.physics._ids().update(spheres_of=env.physics.data.ptr, obstacle_spheres=None)
        rng, rows = np.random.default_rng(2), []
        for _ in range(12):  # starts 4 m from the obstacle, facing it, driving at it
            x, y, heading = *rng.uniform(-5, 5, 2), rng.uniform(-math.pi, math.pi)
            env.task.fixed_layout = Layout((x, y), heading, (x + 4 * math.cos(heading),
                                                             y + 4 * math.sin(heading)))
            env.reset()
            for i in range(30):
                ts = env.step(np.array([0.5, 0.5]) if i % 10 else rng.uniform(-0.5, 0.5, 2))
                rows.append((env.task.step_facts(), env.physics.data.qpos.tobytes()))
                if ts.last():
                    break
        runs.append(rows)
    assert runs[0] == runs[1]
    assert sum(facts[1] for facts, _ in runs[0]) > 30  # the obstacle was touched, often
