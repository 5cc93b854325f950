"""Episode videos rendered headless (offscreen EGL by default), streamed to an mp4.

One or more *subjects* (a policy on a task, e.g. "before learning" and "after learning") run
the same episode layouts in lockstep; every k-th control step each subject's cameras are
rendered into one row of panels, the path so far is drawn as a trail inside the 3D scene, a
text overlay tells episode, step, reward so far and whether the goal was reached, and the
frame goes straight to ffmpeg (frames are streamed, never collected in memory)::

    subject = Subject("after learning", agent, "reach_avoid", {})
    report = render_episodes([subject], random_layouts("reach_avoid", {}, 3), "out.mp4")

A policy is anything with ``begin_episode(obs) -> action`` and
``observe(reward, obs, discount, last, learn=False) -> action or None``; rendering always
passes ``learn=False``, so it never changes a trained agent's weights.
"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import time
from pathlib import Path
from typing import Any, Callable, Sequence

# Headless by default. MuJoCo and dm_control pick their OpenGL backend when first imported,
# so this must run before either is (chaos_mj/__init__.py does the same; a user's own
# MUJOCO_GL, e.g. osmesa or glfw, wins).
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from PIL import Image, ImageDraw, ImageFont  # noqa: E402

from chaos_mj.errors import UserError  # noqa: E402
from chaos_mj.training.episode import observation_vector  # noqa: E402

DEFAULT_CAMERAS = ("top", "follow")
VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov")
GOAL_GROUP, OBSTACLE_GROUP = 4, 5  # tasks.reach_avoid's geom groups, hidden by default
MIN_PANEL_SIDE = 64  # below this the overlay text does not fit

TRAIL_RGBA = np.array([0.55, 0.15, 0.85, 1.0], dtype=np.float32)  # purple: not goal/obstacle
START_RGBA = np.array([1.0, 1.0, 1.0, 1.0], dtype=np.float32)
START_RADIUS = 0.15  # white sphere where the episode started
TRAIL_HEIGHT = 0.03  # just above the floor, under the chassis
TRAIL_SPACING = 0.05  # metres between trail points; turning on the spot adds none
MAX_TRAIL_POINTS = 400

WHITE, GREEN, RED, GREY = (255, 255, 255), (90, 255, 110), (255, 90, 80), (200, 200, 200)


class RenderBackendError(UserError):
    """No offscreen OpenGL context could be made (no EGL display, missing libraries, ...)."""


def backend_error(exc: BaseException) -> RenderBackendError:
    """One line naming the backend, what failed and how to fix it."""
    wanted = os.environ.get("MUJOCO_GL", "")
    what = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    loaded = _loaded_backend()
    if loaded and wanted.lower() in ("egl", "osmesa", "glfw") and wanted.lower() != loaded:
        # mujoco was imported (and chose its backend) before MUJOCO_GL was set
        return RenderBackendError(
            f"cannot render offscreen: mujoco was imported with the {loaded} backend before "
            f"MUJOCO_GL={wanted} took effect ({what}); set MUJOCO_GL=egl in the environment "
            "or import chaos_mj before mujoco")
    return RenderBackendError(
        f"cannot render offscreen with MUJOCO_GL={wanted} ({what}); for headless rendering "
        "install EGL and Mesa (apt-get install libegl1 libgl1-mesa-dri) and use MUJOCO_GL=egl, "
        "or install OSMesa (apt-get install libosmesa6) and set MUJOCO_GL=osmesa")


def _loaded_backend() -> str | None:
    """The OpenGL backend mujoco's renderer actually loaded: "egl", "osmesa", "glfw"..."""
    import sys

    gl_context = sys.modules.get("mujoco.rendering.classic.gl_context")
    module = getattr(getattr(gl_context, "GLContext", None), "__module__", "")
    return module.rsplit(".", 1)[-1] if module.startswith("mujoco.") else None


try:  # dm_control (imported by tasks) opens the EGL display at import time
    import mujoco
    from chaos_mj import tasks
except Exception as _exc:  # ImportError: no display; RuntimeError: bad MUJOCO_GL; ...
    raise backend_error(_exc) from None


# ---------------------------------------------------------------------------- options

@dataclasses.dataclass(frozen=True)
class VideoOptions:
    """How a video looks; sizes are per camera panel."""

    width: int = 320
    height: int = 240
    fps: float = 30.0
    cameras: tuple[str, ...] = DEFAULT_CAMERAS
    every: int = 2
    """Render every k-th control step (the first and last step of an episode always)."""
    max_steps: int | None = None
    """Cut each episode after this many control steps (None: the task's time limit)."""
    hold_seconds: float = 1.0
    """Show the last frame of each episode this long."""
    trail: bool = True
    overlay: bool = True
    shadows: bool = False
    """Off by default: on llvmpipe, shadow maps make the top view 2.5 times slower."""
    antialias: bool = False
    """4x multisampling, the model's default; off by default because on llvmpipe it makes
    every panel 2 to 3 times slower."""

    def validate(self) -> "VideoOptions":
        if not self.cameras:
            raise UserError("give at least one camera")
        for name in ("width", "height"):
            value = getattr(self, name)
            if not _is_int(value) or value < MIN_PANEL_SIDE or value % 2:
                raise UserError(f"video {name} must be an even number of pixels >= "
                                f"{MIN_PANEL_SIDE}, got {value!r}")
        if not _is_number(self.fps) or not 0 < self.fps <= 240:
            raise UserError(f"fps must be a number in (0, 240], got {self.fps!r}")
        if not _is_int(self.every) or self.every < 1:
            raise UserError(f"render every k-th step needs a positive integer k, got {self.every!r}")
        if self.max_steps is not None and (not _is_int(self.max_steps) or self.max_steps < 1):
            raise UserError(f"max steps must be a positive integer, got {self.max_steps!r}")
        if not _is_number(self.hold_seconds) or not 0 <= self.hold_seconds <= 60:
            raise UserError(f"hold must be between 0 and 60 seconds, got {self.hold_seconds!r}")
        return self

    def check_model(self, model) -> None:
        """Cameras exist and panels fit the model's offscreen buffer."""
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
        for camera in self.cameras:
            if camera not in names:
                raise UserError(f"unknown camera {camera!r}; cameras of the model: "
                                f"{', '.join(n for n in names if n)}")
        buffer_w, buffer_h = model.vis.global_.offwidth, model.vis.global_.offheight
        if self.width > buffer_w or self.height > buffer_h:
            raise UserError(f"video size {self.width}x{self.height} exceeds the offscreen buffer "
                            f"{buffer_w}x{buffer_h} (<visual><global offwidth/offheight> "
                            "in assets/scene.xml)")

    @property
    def hold_frames(self) -> int:
        return round(self.hold_seconds * self.fps)


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _is_number(value) -> bool:
    return (isinstance(value, (int, float, np.number)) and not isinstance(value, bool)
            and math.isfinite(value))


def frames_for_episode(steps: int, every: int, hold_frames: int) -> int:
    """Frames an episode of ``steps`` control steps gives: step 0, every k-th, the last, the hold."""
    rendered = steps // every + 1
    if steps % every:
        rendered += 1  # the last step is always shown
    return rendered + hold_frames


# ---------------------------------------------------------------------------- layouts

def random_layouts(task_name: str, task_options: dict, count: int, seed: int = 0) -> list:
    """``count`` episode starts drawn by the task's own sampler from ``seed``."""
    env = load_env(task_name, task_options, seed=seed)
    layouts = []
    for _ in range(count):
        env.reset()
        layouts.append(env.task.last_layout)
    return layouts


def layout_from_numbers(x: float, y: float, heading_deg: float, ox: float, oy: float):
    """A chosen start: robot at (x, y) facing ``heading_deg`` degrees, obstacle at (ox, oy)."""
    values = (x, y, heading_deg, ox, oy)
    if not all(_is_number(v) for v in values):
        raise UserError(f"a layout is five finite numbers X Y HEADING_DEG OX OY, got {values}")
    return tasks.reach_avoid.Layout((float(x), float(y)), math.radians(heading_deg),
                                    (float(ox), float(oy)))


def check_layout(layout, physics) -> None:
    """Robot and obstacle inside the walls and apart, else the physics starts in a collision."""
    half = tasks.reach_avoid.FIELD_HALF_SIZE
    robot_r, obstacle_r = physics.robot_radius(), physics.obstacle_radius()
    for what, (x, y), radius in (("robot", layout.robot_xy, robot_r),
                                 ("obstacle", layout.obstacle_xy, obstacle_r)):
        if max(abs(x), abs(y)) > half - radius:
            raise UserError(f"layout puts the {what} at ({x:g}, {y:g}), outside the field "
                            f"(|x|, |y| <= {half - radius:g})")
    gap = math.dist(layout.robot_xy, layout.obstacle_xy)
    if gap < robot_r + obstacle_r:
        raise UserError(f"layout puts the robot inside the obstacle (centres {gap:.2f} apart)")


def load_env(task_name: str, task_options: dict, seed: int = 0):
    try:
        return tasks.load(task_name, seed=seed, **task_options)
    except tasks.TaskError as exc:
        raise UserError(str(exc)) from None


# ---------------------------------------------------------------------------- rollouts

@dataclasses.dataclass
class Subject:
    """One row of the video: a policy on a task, with the label shown in the overlay."""

    label: str
    policy: Any
    task_name: str = "reach_avoid"
    task_options: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class EpisodeResult:
    label: str
    episode: int
    layout: Any
    steps: int
    ret: float
    reached: bool
    contact_steps: int


class _Rollout:
    """A subject's policy stepping its own env one control step at a time."""

    def __init__(self, subject: Subject, max_steps: int | None):
        self.subject = subject
        self.env = load_env(subject.task_name, subject.task_options)
        self.max_steps = max_steps
        self.done = True

    @property
    def physics(self):
        return self.env.physics

    def start(self, layout) -> None:
        self.env.task.fixed_layout = layout
        ts = self.env.reset()
        self.action = self.subject.policy.begin_episode(observation_vector(ts.observation))
        self.steps, self.ret, self.contact_steps = 0, 0.0, 0
        self.done = self.action is None
        self.trail = Trail(self.physics.robot_xy())

    def advance(self) -> None:
        if self.done:
            return
        if not np.all(np.isfinite(self.action)):
            raise UserError(f"{self.subject.label}: the policy gave a non-finite action "
                            f"{np.asarray(self.action).tolist()} at step {self.steps}")
        ts = self.env.step(self.action)
        self.steps += 1
        self.ret += ts.reward
        self.contact_steps += bool(self.env.task.touching_obstacle)
        last = ts.last() or (self.max_steps is not None and self.steps >= self.max_steps)
        self.action = self.subject.policy.observe(
            ts.reward, observation_vector(ts.observation), ts.discount, last, learn=False)
        self.trail.add(self.physics.robot_xy())
        self.done = last or self.action is None

    @property
    def reached(self) -> bool:
        return bool(self.env.task.reached_goal)

    def result(self, episode: int) -> EpisodeResult:
        return EpisodeResult(self.subject.label, episode, self.env.task.last_layout, self.steps,
                             self.ret, self.reached, self.contact_steps)


# ---------------------------------------------------------------------------- trail

class Trail:
    """The robot's path as points at least ``spacing`` apart, at most MAX_TRAIL_POINTS.

    When full, every other point is dropped and the spacing doubles: older points keep
    their places (no flicker from resampling) and the cost per frame stays bounded.
    """

    def __init__(self, start_xy, spacing: float = TRAIL_SPACING):
        self.spacing = spacing
        self.points = [(float(start_xy[0]), float(start_xy[1]))]

    def add(self, xy) -> None:
        if math.dist(self.points[-1], xy) >= self.spacing:
            self.points.append((float(xy[0]), float(xy[1])))
            if len(self.points) > MAX_TRAIL_POINTS:
                self.points = self.points[::2]
                self.spacing *= 2


def add_trail_to_scene(scene, points_xy: Sequence, line_width: float = 3.0) -> int:
    """Append the path as line segments and a start marker to ``scene``; returns geoms added.

    Called after update_scene, which rebuilds the geom list each frame. Lines rather than
    capsules: on llvmpipe a capsule costs about 0.3 ms to draw, a line almost nothing.
    Never writes past scene.maxgeom: a path longer than the free geoms allow is thinned.
    """
    free = scene.maxgeom - scene.ngeom
    if free < 1 or not points_xy:
        return 0
    points = np.empty((len(points_xy), 3))
    points[:, :2] = points_xy
    points[:, 2] = TRAIL_HEIGHT
    _add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, START_RGBA,
              size=np.array([START_RADIUS, 0.0, 0.0]), pos=points[0])
    free -= 1
    if len(points) < 2 or free < 1:
        return 1
    if len(points) - 1 > free:  # keep both ends, drop evenly in between
        points = points[np.linspace(0, len(points) - 1, free + 1).round().astype(int)]
    line = mujoco.mjtGeom.mjGEOM_LINE
    for start, end in zip(points[:-1], points[1:]):
        mujoco.mjv_connector(_add_geom(scene, line, TRAIL_RGBA), line, line_width, start, end)
    return len(points)  # segments + start marker


_ZERO3, _EYE9 = np.zeros(3), np.eye(3).ravel()


def _add_geom(scene, geom_type, rgba, size=_ZERO3, pos=_ZERO3):
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, geom_type, size, pos, _EYE9, rgba)
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1
    return geom


# ---------------------------------------------------------------------------- rendering

def scene_option() -> "mujoco.MjvOption":
    """Default visibility plus geom groups 4 (goal) and 5 (obstacle), off in MuJoCo's default."""
    option = mujoco.MjvOption()
    option.geomgroup[GOAL_GROUP] = 1
    option.geomgroup[OBSTACLE_GROUP] = 1
    return option


def open_renderer(model, width: int, height: int) -> "mujoco.Renderer":
    """mujoco.Renderer, with a failure to get an OpenGL context as one clear line."""
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except ValueError as exc:  # size beyond the offscreen buffer (checked earlier too)
        raise UserError(str(exc).splitlines()[0]) from None
    except Exception as exc:  # mujoco.FatalError, GL errors: no usable context
        raise backend_error(exc) from None


class SceneRenderer:
    """One offscreen renderer and scene for one physics, reused for every frame."""

    def __init__(self, physics, options: VideoOptions):
        self._model, self._data = physics.model.ptr, physics.data.ptr
        self._options = options
        # Read when the OpenGL context is made; a visual setting only, physics is unaffected.
        self._model.vis.quality.offsamples = 4 if options.antialias else 0
        self._renderer = open_renderer(self._model, options.width, options.height)
        self._scene_option = scene_option()
        self._pixels = {camera: np.empty((options.height, options.width, 3), np.uint8)
                        for camera in options.cameras}
        self._line_width = max(2.0, options.height / 80)  # pixels: 3 at 240 rows

    def render(self, camera: str, trail_points=None) -> np.ndarray:
        """The camera's view now; the returned buffer is reused by the next call."""
        renderer = self._renderer
        renderer.update_scene(self._data, camera=camera, scene_option=self._scene_option)
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self._options.shadows
        if trail_points is not None:
            add_trail_to_scene(renderer.scene, trail_points, self._line_width)
        return renderer.render(out=self._pixels[camera])

    def close(self) -> None:
        self._renderer.close()


# ---------------------------------------------------------------------------- overlay

_FONTS: dict[int, Any] = {}


def _font(size: int):
    if size not in _FONTS:
        try:
            _FONTS[size] = ImageFont.load_default(size=size)  # scalable with FreeType
        except (TypeError, ImportError, OSError):
            _FONTS[size] = ImageFont.load_default()
    return _FONTS[size]


def draw_text_block(draw: ImageDraw.ImageDraw, xy, lines, size: int) -> None:
    """Lines of (text, colour), outlined in black so they read on any background."""
    font = _font(size)
    x, y = xy
    for text, colour in lines:
        draw.text((x, y), text, fill=colour, font=font, stroke_width=max(1, size // 10),
                  stroke_fill=(0, 0, 0))
        y += int(size * 1.25)


def status_lines(label: str, rollout: "_Rollout", episode: int, episodes: int) -> list:
    lines = [(label, WHITE),
             (f"episode {episode}/{episodes}  step {rollout.steps}", WHITE),
             (f"reward so far {rollout.ret:+.2f}", WHITE)]
    if rollout.contact_steps:
        lines.append((f"touched obstacle {rollout.contact_steps} steps", RED))
    if rollout.reached:
        lines.append(("GOAL REACHED", GREEN))
    elif rollout.done:
        lines.append(("episode over, goal not reached", GREY))
    return lines


# ---------------------------------------------------------------------------- writing

class VideoWriter:
    """Frames streamed to ffmpeg (imageio-ffmpeg's binary) as H.264; written to a temporary
    name and moved into place on success, so a failed render leaves no broken video."""

    def __init__(self, path: Path, fps: float):
        import imageio.v2 as iio

        self.path = Path(path)
        self.partial = self.path.with_name(f".{self.path.stem}.partial{self.path.suffix}")
        self.frames = 0
        # macro_block_size 2: yuv420p needs even sizes (validated), so ffmpeg never rescales.
        self._writer = iio.get_writer(
            self.partial, format="FFMPEG", mode="I", fps=fps, codec="libx264",
            pixelformat="yuv420p", macro_block_size=2, quality=7, ffmpeg_log_level="error",
            output_params=["-preset", "veryfast"])

    def write(self, frame: np.ndarray, repeat: int = 1) -> None:
        for _ in range(repeat):
            self._writer.append_data(frame)
        self.frames += repeat

    def close(self, keep: bool = True) -> None:
        self._writer.close()
        if keep:
            os.replace(self.partial, self.path)
        else:
            self.partial.unlink(missing_ok=True)


def write_gif(video: Path, gif: Path, fps: float, width: int) -> None:
    """Convert the finished video to a GIF with one palette; ffmpeg streams it too."""
    import imageio_ffmpeg

    fps = min(fps, 25.0)  # GIF delays are in 1/100 s; faster than 25 fps plays unevenly
    graph = (f"fps={fps:g},scale={width}:-1:flags=lanczos,split[a][b];"
             "[a]palettegen=stats_mode=diff[p];[b][p]paletteuse=dither=bayer:bayer_scale=4")
    command = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-loglevel", "error", "-i", str(video),
               "-filter_complex", graph, "-loop", "0", str(gif)]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        reason = (done.stderr.strip().splitlines() or ["ffmpeg failed"])[-1]
        raise UserError(f"cannot write the GIF {gif}: {reason}")


# ---------------------------------------------------------------------------- the video

@dataclasses.dataclass
class RenderReport:
    path: Path
    gif: Path | None
    frames: int
    width: int
    height: int
    seconds: float
    """Wall time of the whole call, set-up (envs, OpenGL contexts) and GIF included."""
    loop_seconds: float
    """Wall time of the frame loop alone: stepping, rendering, overlay and encoding."""
    episodes: list[EpisodeResult]


class _Compositor:
    """Rows of subjects x columns of cameras in one frame, with the overlay drawn on it."""

    def __init__(self, rows: int, options: VideoOptions):
        self.options = options
        self.frame = np.zeros((rows * options.height, len(options.cameras) * options.width, 3),
                              np.uint8)
        self.text_size = max(10, options.height // 18)

    def put(self, row: int, column: int, panel: np.ndarray) -> None:
        h, w = self.options.height, self.options.width
        self.frame[row * h:(row + 1) * h, column * w:(column + 1) * w] = panel

    def finish(self, overlays: list[list]) -> np.ndarray:
        """The frame with each row's status in its first panel and camera names; a new array."""
        if not self.options.overlay:
            return self.frame
        image = Image.fromarray(self.frame)
        draw = ImageDraw.Draw(image)
        small, h, w = max(9, self.text_size - 2), self.options.height, self.options.width
        for row, lines in enumerate(overlays):
            if row:  # a dark rule between the rows of a comparison
                draw.line([(0, row * h), (image.width, row * h)], fill=(0, 0, 0), width=2)
            draw_text_block(draw, (6, row * h + 4), lines, self.text_size)
            for column, camera in enumerate(self.options.cameras):
                draw_text_block(draw, (column * w + 6, (row + 1) * h - small - 6),
                                [(camera, GREY)], small)
        return np.asarray(image)


def render_episodes(subjects: Sequence[Subject], layouts: Sequence, path, options=VideoOptions(),
                    gif: Path | None = None,
                    on_episode: Callable[[list[EpisodeResult]], None] | None = None) -> RenderReport:
    """Roll every subject out on every layout, in lockstep, and stream the video to ``path``.

    Each frame has one row per subject and one panel per camera. A subject that ends its
    episode early (goal reached) keeps showing its last view until all have ended.
    """
    options.validate()
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise UserError(f"video file must end in {', '.join(VIDEO_SUFFIXES)}, got {path.name}")
    if not subjects or not layouts:
        raise UserError("nothing to render: give at least one subject and one layout")
    start = time.perf_counter()
    rollouts = [_Rollout(subject, options.max_steps) for subject in subjects]
    for rollout in rollouts:
        options.check_model(rollout.physics.model.ptr)
        for layout in layouts:
            check_layout(layout, rollout.physics)
    renderers = [SceneRenderer(rollout.physics, options) for rollout in rollouts]
    compositor = _Compositor(len(rollouts), options)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        writer = VideoWriter(path, options.fps)
    except OSError as exc:
        raise UserError(f"cannot write the video {path}: {exc.strerror or exc}") from None
    results, ok = [], False
    loop_start = time.perf_counter()
    try:
        for index, layout in enumerate(layouts, start=1):
            episode = _render_episode(rollouts, renderers, compositor, writer, layout,
                                      index, len(layouts))
            results.extend(episode)
            if on_episode is not None:
                on_episode(episode)
        ok = True
    finally:
        writer.close(keep=ok)
        loop_seconds = time.perf_counter() - loop_start
        for renderer in renderers:
            renderer.close()
    if gif is not None:
        write_gif(path, Path(gif), options.fps, compositor.frame.shape[1])
    height, width = compositor.frame.shape[:2]
    return RenderReport(path, Path(gif) if gif else None, writer.frames, width, height,
                        time.perf_counter() - start, loop_seconds, results)


def _render_episode(rollouts, renderers, compositor, writer, layout, index, episodes):
    options = compositor.options
    for rollout in rollouts:
        rollout.start(layout)
    shown_steps = [-1] * len(rollouts)  # step each row's panels last showed

    def emit() -> np.ndarray:
        for row, (rollout, renderer) in enumerate(zip(rollouts, renderers)):
            if shown_steps[row] == rollout.steps:
                continue  # unchanged since the last frame (its episode ended): keep the panels
            trail = rollout.trail.points if options.trail else None
            for column, camera in enumerate(options.cameras):
                compositor.put(row, column, renderer.render(camera, trail))
            shown_steps[row] = rollout.steps
        overlays = [status_lines(r.subject.label, r, index, episodes) for r in rollouts]
        frame = compositor.finish(overlays)
        writer.write(frame)
        return frame

    frame = emit()
    step = 0
    while not all(rollout.done for rollout in rollouts):
        for rollout in rollouts:
            rollout.advance()
        step += 1
        if step % options.every == 0 or all(rollout.done for rollout in rollouts):
            frame = emit()
    writer.write(frame, repeat=options.hold_frames)
    return [rollout.result(index) for rollout in rollouts]
