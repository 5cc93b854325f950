"""Drawing and encoding frames headless: the offscreen OpenGL context, the path in the
scene, the text overlay, the mp4 and GIF writers.

`SceneRenderer` renders a camera of a physics into a reused buffer (EGL through Mesa's
llvmpipe on a machine without a GPU); `Trail` and `add_trail_to_scene` draw the robot's path
inside the 3D scene; `Compositor` lays the panels out and `draw_text_block` writes the overlay
on a dark, semi-transparent box; `VideoWriter` streams frames to ffmpeg and `write_gif`
converts the finished video. A failure to get an OpenGL context is one clear line
(`RenderBackendError`).
"""

from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path
from typing import Any, Sequence

# Headless by default. MuJoCo and dm_control pick their OpenGL backend when first imported,
# so this must run before either is (chaos_mj/__init__.py does the same; a user's own
# MUJOCO_GL, e.g. osmesa or glfw, wins).
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from PIL import Image, ImageDraw, ImageFont  # noqa: E402

from chaos_mj.errors import UserError  # noqa: E402

TRAIL_RGBA = np.array([0.55, 0.15, 0.85, 1.0], dtype=np.float32)  # purple: not goal/obstacle
START_RGBA = np.array([1.0, 1.0, 1.0, 1.0], dtype=np.float32)
START_RADIUS = 0.15  # white sphere where the episode started
TRAIL_HEIGHT = 0.03  # just above the floor, under the chassis
TRAIL_SPACING = 0.05  # metres between trail points; turning on the spot adds none
MAX_TRAIL_POINTS = 400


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


try:  # dm_control (imported by the tasks) opens the EGL display at import time
    import mujoco
    from chaos_mj import tasks  # noqa: F401
except Exception as _exc:  # ImportError: no display; RuntimeError: bad MUJOCO_GL; ...
    raise backend_error(_exc) from None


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

def scene_option(geom_groups: Sequence[int] = ()) -> "mujoco.MjvOption":
    """MuJoCo's default visibility plus `geom_groups` (a task's RENDER_GEOM_GROUPS: groups
    that only its sensors see otherwise)."""
    option = mujoco.MjvOption()
    for group in geom_groups:
        option.geomgroup[group] = 1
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

    def __init__(self, physics, options, geom_groups: Sequence[int] = ()):
        self._model, self._data = physics.model.ptr, physics.data.ptr
        self._options = options
        # Read when the OpenGL context is made; a visual setting only, physics is unaffected.
        self._model.vis.quality.offsamples = 4 if options.antialias else 0
        self._renderer = open_renderer(self._model, options.width, options.height)
        self._scene_option = scene_option(geom_groups)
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

WHITE, GREEN, RED, GREY = (255, 255, 255), (90, 255, 110), (255, 90, 80), (200, 200, 200)
BACKING_RGBA = (0, 0, 0, 165)
"""Behind every text block: black at 65 % opacity, so white and grey text reads on the pale
floor while the scene stays visible through it."""

_FONTS: dict[int, Any] = {}


def _font(size: int):
    if size not in _FONTS:
        try:
            _FONTS[size] = ImageFont.load_default(size=size)  # scalable with FreeType
        except (TypeError, ImportError, OSError):
            _FONTS[size] = ImageFont.load_default()
    return _FONTS[size]


def draw_text_block(draw: ImageDraw.ImageDraw, xy, lines, size: int, backing=BACKING_RGBA,
                    max_width: int | None = None) -> tuple[int, int, int, int]:
    """Lines of (text, colour) on a dark box (``backing``, an RGBA fill; None: no box, the text
    outlined in black instead); a line wider than ``max_width`` pixels wraps at spaces.
    ``draw`` must be in RGBA mode (``ImageDraw.Draw(image, "RGBA")``) for the box to blend.
    Returns the box (x0, y0, x1, y1), inclusive pixel bounds.

    On the box the text needs no outline, and outlined text costs 4 to 5 ms a frame more.
    """
    font = _font(size)
    x, y = xy
    stroke = 0 if backing is not None else max(1, size // 10)
    line_height, pad = int(size * 1.25), max(2, size // 4)
    lines = [(part, colour) for text, colour in lines
             for part in _wrap(draw, text, font, max_width)]
    if not lines:
        return (x, y, x, y)
    right = max(draw.textbbox((x, y), text, font=font, stroke_width=stroke)[2]
                for text, _ in lines)
    box = (x - pad, y - pad, right + pad, y + line_height * (len(lines) - 1) + size + pad)
    if backing is not None:
        draw.rounded_rectangle(box, radius=pad, fill=backing)
    for text, colour in lines:
        draw.text((x, y), text, fill=colour, font=font, stroke_width=stroke,
                  stroke_fill=(0, 0, 0))
        y += line_height
    return box


def _wrap(draw, text: str, font, max_width: int | None) -> list[str]:
    """``text`` as lines at most ``max_width`` pixels wide, broken at spaces (a single word
    wider than that stays whole)."""
    if max_width is None or draw.textlength(text, font=font) <= max_width:
        return [text]
    lines, line = [], ""
    for word in text.split(" "):
        candidate = f"{line} {word}" if line else word
        if line and draw.textlength(candidate, font=font) > max_width:
            lines.append(line)
            line = "  " + word  # continuation lines indented
        else:
            line = candidate
    return lines + [line]


STATUS_WIDTH = 0.45
"""A row's status block wraps to this fraction of the panel's width: in the top view the
goal (fixed at the top centre) stays clear of it."""


class Compositor:
    """Rows of subjects x columns of cameras in one frame, with the overlay drawn on it.

    ``options`` has width, height (of a panel), cameras and overlay (`video.VideoOptions`).
    After `finish`, ``boxes`` holds the overlay's text boxes of that frame: (kind, (x0, y0,
    x1, y1)) with kind "status" (a row's status, in its first panel) or "camera" (a camera's
    name, bottom left of its panel).
    """

    def __init__(self, rows: int, options):
        self.options = options
        self.frame = np.zeros((rows * options.height, len(options.cameras) * options.width, 3),
                              np.uint8)
        self.text_size = max(10, options.height // 18)
        self.boxes: list[tuple[str, tuple[int, int, int, int]]] = []

    def put(self, row: int, column: int, panel: np.ndarray) -> None:
        h, w = self.options.height, self.options.width
        self.frame[row * h:(row + 1) * h, column * w:(column + 1) * w] = panel

    def finish(self, overlays: list[list]) -> np.ndarray:
        """The frame with each row's status in its first panel and camera names; a new array."""
        self.boxes = []
        if not self.options.overlay:
            return self.frame
        image = Image.fromarray(self.frame)
        draw = ImageDraw.Draw(image, "RGBA")
        small, h, w = max(9, self.text_size - 2), self.options.height, self.options.width
        wrap = round(STATUS_WIDTH * w) - 12
        for row, lines in enumerate(overlays):
            if row:  # a dark rule between the rows of a comparison
                draw.line([(0, row * h), (image.width, row * h)], fill=(0, 0, 0), width=2)
            self.boxes.append(("status", draw_text_block(draw, (6, row * h + 6), lines,
                                                         self.text_size, max_width=wrap)))
            for column, camera in enumerate(self.options.cameras):
                self.boxes.append(("camera", draw_text_block(
                    draw, (column * w + 6, (row + 1) * h - small - 6), [(camera, GREY)], small)))
        return np.asarray(image)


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


GIF_FPS = 10.0
GIF_SCALE = 0.75
GIF_MIN_WIDTH = 320
GIF_COLOURS = 48


def gif_width(width: int) -> int:
    """The GIF's width for a video ``width`` pixels wide: GIF_SCALE of it (even), but never
    below GIF_MIN_WIDTH (a one-panel 320 px video keeps its size)."""
    return min(width, max(GIF_MIN_WIDTH, 2 * round(width * GIF_SCALE / 2)))


def write_gif(video: Path, gif: Path, fps: float, width: int) -> None:
    """Convert the finished video to a GIF; ffmpeg streams it too.

    A GIF stores every frame as palette-indexed LZW, so a full-motion one is huge (the follow
    view moves every frame): the default ``chaos-mj render --untrained --gif`` (640x240, 30 fps,
    3 episodes, 38.7 s) was 23.7 MB against 2.4 MB for the mp4; it is now about 3.8 MB. Traded
    for that: the frame rate, min(``fps``, GIF_FPS = 10), so a 30 fps video loses two frames
    in three (same duration, jerkier motion); the size, GIF_SCALE = 3/4 of ``width`` (not below
    GIF_MIN_WIDTH = 320 px; the overlay text shrinks with it); the colours, one palette of
    GIF_COLOURS = 48 for the whole GIF, without dithering (flat bands where the shading is
    smooth, small objects' colours approximated). The mp4 keeps full quality.
    """
    import imageio_ffmpeg

    fps = min(fps, GIF_FPS)
    graph = (f"fps={fps:g},scale={gif_width(width)}:-2:flags=lanczos,split[a][b];"
             f"[a]palettegen=max_colors={GIF_COLOURS}:stats_mode=full[p];"
             "[b][p]paletteuse=dither=none:diff_mode=rectangle")
    command = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-loglevel", "error", "-i", str(video),
               "-filter_complex", graph, "-loop", "0", str(gif)]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        reason = (done.stderr.strip().splitlines() or ["ffmpeg failed"])[-1]
        raise UserError(f"cannot write the GIF {gif}: {reason}")
