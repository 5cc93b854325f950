"""Episode videos: rendered headless, streamed to mp4, decodable; clean CLI errors."""

from __future__ import annotations

import os
import subprocess
import sys

import imageio.v2 as iio
import numpy as np
import pytest

from chaos_mj.viz import scene as viz_scene, video as render  # sets MUJOCO_GL=egl before mujoco is imported
from chaos_mj.cli import main

import mujoco  # noqa: E402  (after chaos_mj.render: the EGL backend is chosen)
from chaos_mj import tasks  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Robot at (0, -4) facing the goal, obstacle off to the side: nothing is touched in a
# short episode, so no goal or obstacle colour can come from the overlay text.
LAYOUT = render.chosen_layout("reach_avoid", {}, [0.0, -4.0, 80.0, 5.0, 2.0])


class CurvingStub:
    """A policy that drives a curve and records whether it was ever asked to learn."""

    last_td = last_output_change = 0.0  # the Learner protocol's read-outs

    def __init__(self):
        self.learn_flags = []

    def begin_episode(self, obs):
        assert np.shape(obs) == (144,)
        return np.array([0.5, 0.35])

    def observe(self, reward, obs, discount, last, learn=True):
        self.learn_flags.append(learn)
        return None if last else np.array([0.5, 0.35])


def decode(path):
    reader = iio.get_reader(path)
    try:
        return [frame for frame in reader]
    finally:
        reader.close()


def count_colour(panel: np.ndarray, colour: str) -> int:
    r, g, b = (panel[..., i].astype(int) for i in range(3))
    masks = {"green": (g > 150) & (g - r > 60) & (g - b > 60),  # goal
             "red": (r > 150) & (r - g > 80) & (r - b > 80),  # obstacle
             "purple": (b > 150) & (r > 90) & (g < 90)}  # trail
    return int(np.count_nonzero(masks[colour]))


# ---------------------------------------------------------------------------- the renderer

@pytest.fixture(scope="module")
def short_video(tmp_path_factory):
    path = tmp_path_factory.mktemp("video") / "short.mp4"
    stub = CurvingStub()
    options = render.VideoOptions(fps=10, every=2, max_steps=9, hold_seconds=0.2)
    report = render.render_episodes([render.Subject("stub", stub)], [LAYOUT, LAYOUT], path,
                                    options)
    return path, report, stub, options


def test_short_video_decodes_to_the_expected_frames(short_video):
    path, report, _, options = short_video
    per_episode = render.frames_for_episode(9, every=2, hold_frames=options.hold_frames)
    assert per_episode == 5 + 1 + 2  # steps 0, 2, 4, 6, 8; the last (9); 2 held
    frames = decode(path)
    assert report.frames == len(frames) == 2 * per_episode
    assert {frame.shape for frame in frames} == {(240, 640, 3)}  # top | follow
    assert (report.width, report.height) == (640, 240)
    assert not list(path.parent.glob(".*partial*"))  # the temporary file was moved in place


def test_frames_are_not_blank_and_show_goal_obstacle_and_trail(short_video):
    path, _, _, _ = short_video
    frames = decode(path)
    for frame in frames:
        assert frame.std() > 20  # a real picture, not one flat colour
    first_top, last_top = frames[0][:, :320], frames[-1][:, :320]
    for top in (first_top, last_top):
        assert count_colour(top, "green") > 40, "goal not visible in the top view"
        assert count_colour(top, "red") > 80, "obstacle not visible in the top view"
    # The trail is drawn in the scene as the robot moves: none at step 0, some at the end.
    assert count_colour(last_top, "purple") > count_colour(first_top, "purple") + 5


def test_rendering_never_asks_the_policy_to_learn(short_video):
    _, report, stub, _ = short_video
    assert stub.learn_flags and not any(stub.learn_flags)
    assert [r.steps for r in report.episodes] == [9, 9]
    assert not any(r.success for r in report.episodes)


def _scene_with_world(maxgeom: int):
    env = tasks.load("reach_avoid", seed=0)
    env.reset()
    model, data = env.physics.model.ptr, env.physics.data.ptr
    scene = mujoco.MjvScene(model, maxgeom=maxgeom)
    camera = mujoco.MjvCamera()
    mujoco.mjv_updateScene(model, data, viz_scene.scene_option(tasks.reach_avoid.ReachAvoid.RENDER_GEOM_GROUPS), None, camera,
                           mujoco.mjtCatBit.mjCAT_ALL, scene)
    return scene


def test_trail_geoms_are_added_and_capped_by_maxgeom():
    scene = _scene_with_world(maxgeom=1000)
    world = scene.ngeom
    assert viz_scene.add_trail_to_scene(scene, [(0.0, 0.1 * i) for i in range(10)]) == 10
    assert scene.ngeom == world + 10  # 9 segments and the start marker

    scene = _scene_with_world(maxgeom=30)
    world = scene.ngeom
    added = viz_scene.add_trail_to_scene(scene, [(0.01 * i, 0.0) for i in range(500)])
    assert scene.ngeom == scene.maxgeom and added == 30 - world


def test_scene_option_shows_goal_and_obstacle_groups():
    groups = viz_scene.scene_option(tasks.reach_avoid.ReachAvoid.RENDER_GEOM_GROUPS).geomgroup
    assert groups[4] and groups[5]


def test_trail_thins_itself_and_keeps_its_start():
    trail = viz_scene.Trail((0.0, 0.0))
    for i in range(1, 3000):
        trail.add((0.06 * i, 0.0))
    assert len(trail.points) <= viz_scene.MAX_TRAIL_POINTS
    assert trail.points[0] == (0.0, 0.0)
    assert trail.points[-1][0] > 0.9 * 0.06 * 2999 - 2 * trail.spacing


# ---------------------------------------------------------------------------- the CLI

def _error_line(capsys) -> str:
    out, err = capsys.readouterr()
    assert "Traceback" not in err + out
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("chaos-mj: error: ")
    return lines[0]


@pytest.mark.parametrize("flags, message", [
    (["--camera", "top,side"], "unknown camera 'side'"),
    (["--size", "800x600"], "exceeds the offscreen buffer 640x640"),
    (["--size", "321x240"], "even number of pixels"),
    (["--size", "big"], "WIDTHxHEIGHT"),
    (["--fps", "0"], "--fps"),
    (["--fps", "-5"], "--fps"),
    (["--fps", "fast"], "--fps must be a number"),
    (["--every", "0"], "--every"),
    (["--output", "video.avi"], "must end in .mp4"),
])
def test_bad_options_give_one_error_line_and_exit_2(flags, message, capsys, tmp_path):
    argv = ["render", "--untrained", "--max-steps", "2", "--episodes", "1",
            "--output", str(tmp_path / "v.mp4"), *flags]
    assert main(argv) == 2
    assert message in _error_line(capsys)
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize("argv, message", [
    (["render", "/no/such/run"], "no run directory or checkpoint at /no/such/run"),
    (["render"], "give a run directory or checkpoint"),
    (["render", "--untrained", "--compare-initial"], "needs a run directory"),
])
def test_missing_or_contradictory_sources_exit_2(argv, message, capsys):
    assert main(argv) == 2
    assert message in _error_line(capsys)


@pytest.mark.parametrize("backend_env, message", [
    # libglvnd finds no EGL driver: what a machine without libegl1/Mesa looks like.
    ({"MUJOCO_GL": "egl", "__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent.json"},
     "cannot render offscreen with MUJOCO_GL=egl"),
    ({"MUJOCO_GL": "bogus"}, "cannot render offscreen with MUJOCO_GL=bogus"),
])
def test_no_egl_display_gives_one_line_naming_the_fix(backend_env, message, tmp_path):
    env = {**os.environ, **backend_env}
    done = subprocess.run(
        [sys.executable, "-m", "chaos_mj.cli", "render", "--untrained", "--episodes", "1",
         "--max-steps", "2", "--output", str(tmp_path / "v.mp4")],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert message in lines[0] and "MUJOCO_GL=osmesa" in lines[0] and "libegl1" in lines[0]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("runs") / "tiny"
    assert main(["train", "--episodes", "2", "--run-dir", str(run_dir), "--quiet",
                 "--task-option", "time_limit_steps=60"]) == 0
    return run_dir


def test_render_a_run_before_vs_after_learning(tiny_run, tmp_path, capsys):
    video = tmp_path / "compare.mp4"
    argv = ["render", str(tiny_run), "--compare-initial", "--episodes", "1",
            "--max-steps", "12", "--every", "3", "--size", "160x120", "--fps", "10",
            "--hold", "0", "--output", str(video), "--gif"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "before learning" in out and "after learning (2 episodes)" in out
    frames = decode(video)
    assert len(frames) == render.frames_for_episode(12, every=3, hold_frames=0)
    assert frames[0].shape == (240, 320, 3)  # 2 rows (before, after) x 2 cameras
    gif = video.with_suffix(".gif")
    assert gif.is_file() and len(decode(gif)) > 1


def test_rendering_a_trained_agent_leaves_its_weights_alone(tiny_run, tmp_path):
    from chaos_mj.training import load_agent

    loaded = load_agent(tiny_run)
    weights = ("W_in", "W_fb", "W_out", "b_out", "critic_W_in", "critic_w_out")
    before = {name: getattr(loaded.agent, name).copy() for name in weights}
    subject = render.Subject("trained", loaded.agent, loaded.task_name, loaded.task_options)
    options = render.VideoOptions(width=160, height=120, cameras=("top",), every=5,
                                  max_steps=20, hold_seconds=0)
    render.render_episodes([subject], [LAYOUT], tmp_path / "t.mp4", options)
    for name in weights:
        np.testing.assert_array_equal(getattr(loaded.agent, name), before[name], err_msg=name)


# ---------------------------------------------------------------------------- how it looks

def _view(camera: str, values, size=(320, 240)):
    env = tasks.load("reach_avoid", seed=0)
    env.task.fixed_layout = render.chosen_layout("reach_avoid", {}, values)
    env.reset()
    options = render.VideoOptions(width=size[0], height=size[1], cameras=(camera,))
    renderer = viz_scene.SceneRenderer(env.physics, options, env.task.RENDER_GEOM_GROUPS)
    try:
        return renderer.render(camera).copy()
    finally:
        renderer.close()


def test_wheels_and_heading_marker_are_visual_only():
    model = tasks.load("reach_avoid", seed=0).physics.model
    visual = ["left_wheel_visual", "right_wheel_visual", "left_wheel_spoke", "right_wheel_spoke",
              "heading_marker"]
    for name in visual:
        geom = model.name2id(name, "geom")
        assert model.geom_group[geom] == 2, name  # drawn by default, not by the sensors
        assert model.geom_contype[geom] == 0 and model.geom_conaffinity[geom] == 0, name
    robot = model.name2id("robot", "body")
    assert model.body_subtreemass[robot] == pytest.approx(2.5)  # chassis 2, wheels, casters
    for side in ("left", "right"):
        assert model.body_mass[model.name2id(f"{side}_wheel", "body")] == pytest.approx(0.2)
    backdrop = model.name2id("backdrop", "geom")
    assert model.geom_contype[backdrop] == 0 and model.geom_conaffinity[backdrop] == 0


def test_heading_marker_is_clearly_visible_in_the_top_view():
    top = _view("top", [0.0, -4.0, 80.0, 5.0, 2.0]).astype(int)
    r, g, b = top[..., 0], top[..., 1], top[..., 2]
    yellow = np.count_nonzero((r > 200) & (g > 170) & (b < 110))
    assert yellow >= 12, yellow  # the old 0.24 m bar gave 2 or 3 pixels


@pytest.mark.parametrize("values", [[-8.5, 8.5, 45.0, 3.0, 3.0], [8.5, -8.5, 135.0, 4.0, 0.0]])
def test_follow_view_from_a_corner_shows_ground_not_black_space(values):
    follow = _view("follow", values)
    black = np.count_nonzero(follow.max(axis=2) < 20) / follow.shape[0] / follow.shape[1]
    assert black < 0.01, black  # beyond the walls: the dark backdrop, not the empty background
    assert follow.std() > 20


def test_gif_is_scaled_palettised_and_slower(short_video, tmp_path):
    from PIL import Image, ImageSequence

    path, report, _, options = short_video
    gif = tmp_path / "short.gif"
    render.write_gif(path, gif, fps=30.0, width=report.width)
    with Image.open(gif) as image:
        assert image.size == (viz_scene.gif_width(640), 180) == (480, 180)
        assert image.info["duration"] >= 100  # at most 10 frames a second
        colours = {colour for frame in ImageSequence.Iterator(image)
                   for _, colour in frame.convert("RGB").getcolors(1 << 16)}
        assert len(colours) <= viz_scene.GIF_COLOURS + 1  # + transparency of unchanged pixels
    assert viz_scene.gif_width(320) == 320 and viz_scene.gif_width(960) == 720
