"""Headless rendering for every test, whatever module imports mujoco first."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
