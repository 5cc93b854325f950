"""The conventional RL baselines of `chaos-mj compare`: Stable-Baselines3 algorithms, no
registered learner (no run directory, config or checkpoints of chaos_mj's own).

Each is an algorithm class and a policy, run with the library's default hyper-parameters on
the task's Gymnasium environment (`chaos_mj.experiments.compare.run_baseline`):

- ``ppo``: Stable-Baselines3's ``PPO("MlpPolicy")``, a feed-forward policy (no memory);
- ``recurrent_ppo``: sb3-contrib's ``RecurrentPPO("MlpLstmPolicy")``, PPO with an LSTM in
  the actor and the critic: the memory baseline of a task whose input hides what happened
  (the rooms task's ``memory=true``).

Both need PyTorch and the ``baselines`` extra. This module imports neither, so the command
line can name the baselines without loading them.
"""

from __future__ import annotations

import dataclasses

INSTALL = "pip install torch (CPU build) then pip install 'chaos-mj[baselines]'"
"""How to get the baselines' libraries (PyPI's torch pulls CUDA wheels on Linux)."""


@dataclasses.dataclass(frozen=True)
class Baseline:
    """One library algorithm as a comparison agent."""

    module: str
    """The module that holds the algorithm (imported when a run starts)."""
    algorithm: str
    """The algorithm class in it."""
    policy: str
    """The policy name passed to the algorithm."""
    label: str
    """The agent's name in tables and plots."""
    setting: str
    """How the report states its settings."""


BASELINES = {
    "ppo": Baseline("stable_baselines3", "PPO", "MlpPolicy", "PPO (Stable-Baselines3)",
                    "PPO with Stable-Baselines3's defaults"),
    "recurrent_ppo": Baseline("sb3_contrib", "RecurrentPPO", "MlpLstmPolicy",
                              "RecurrentPPO (sb3-contrib, LSTM)",
                              "RecurrentPPO (MlpLstmPolicy) with sb3-contrib's defaults"),
}
"""Agent name -> baseline, in the order compare runs and reports them."""
