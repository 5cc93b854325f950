"""chaos_mj: chaos-based reinforcement learning (Shibata & Goto, RLDM 2017) in MuJoCo."""

import os as _os

# Headless by default: dm_control and mujoco's renderer read MUJOCO_GL when first imported.
_os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
