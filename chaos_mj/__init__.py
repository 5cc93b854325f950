"""chaos_mj: chaos-based reinforcement learning (Shibata & Goto, RLDM 2017) in MuJoCo.

Subpackages, one job each: ``tasks`` (dm_control tasks, installed from the repository's
top-level ``tasks/``), ``assets`` (MJCF, from ``assets/``), ``learners``, ``training``,
``analysis``, ``experiments``, ``viz`` and ``cli``.
"""

import os as _os
from pathlib import Path as _Path

# Headless by default: dm_control and mujoco's renderer read MUJOCO_GL when first imported.
_os.environ.setdefault("MUJOCO_GL", "egl")

# Installed, tasks/ and assets/ are chaos_mj.tasks and chaos_mj.assets (pyproject's
# package-dir). In a source checkout they sit beside this folder: let the package find them
# there too, so `python -m chaos_mj.cli` works from the repository root without installing.
_here = _Path(__file__).resolve().parent
if not (_here / "tasks").is_dir() and (_here.parent / "tasks" / "__init__.py").is_file():
    __path__.append(str(_here.parent))  # noqa: F821 (a package's __path__)

__version__ = "0.1.0"
