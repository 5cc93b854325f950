"""Learners that `chaos-mj train --agent NAME` can run, and how to build one for a task.

Every learner implements `protocol.Learner` (and the recurrent ones `protocol.ChaosProbe`),
has its own config dataclass (`from_dict`, `to_dict`, `replace`, a docstring per field) and
named presets; one folder each (config, plain-numpy reference of its equations, numba
kernels, the learner class). It is sized from the task's specs, never from task constants,
and takes its action bounds from the action spec where that is bounded.

Layout::

    protocol.py        Learner, ChaosProbe: what training and analysis need of a learner
    config.py          ConfigFields: typed, documented config dataclasses; presets
    recurrent.py       RecurrentActorCritic: what both learners share (arrays, state dict, ...)
    reference.py       plain-numpy reference of the shared parts (actor forward pass, critic)
    shared_kernels.py  their numba fast path, and the array primitives
    chaotic/, noise/   config.py, reference.py (the equations), kernels.py, learner.py
    td3_cbrl/          config.py, reference.py, replay.py, networks.py (JAX), learner.py
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from chaos_mj.errors import UserError
from chaos_mj.learners.chaotic import config as chaotic_config
from chaos_mj.learners.chaotic.learner import ChaoticActorCritic
from chaos_mj.learners.noise import config as noise_config
from chaos_mj.learners.noise.learner import NoiseActorCritic
from chaos_mj.learners.protocol import ChaosProbe, Learner
from chaos_mj.learners.td3_cbrl import config as td3_cbrl_config

__all__ = ["LEARNERS", "ChaosProbe", "Learner", "LearnerSpec", "bounds_from_spec", "build_learner",
           "learner_spec", "sizes_from_specs"]


@dataclasses.dataclass(frozen=True)
class LearnerSpec:
    """A learner class, its config class and its named presets."""

    learner_class: type
    config_class: type
    presets: dict
    earlier_values: dict = dataclasses.field(default_factory=dict)
    """Config fields added after runs were first recorded -> the value such a run (whose
    recorded config lacks the field) was trained with; needed only once a field's default
    differs from that value (`RunDirectory.read_config` pins it)."""

    def make_config(self, preset: str, overrides: dict[str, Any]):
        if preset not in self.presets:
            raise UserError(f"unknown preset {preset!r}; known presets: {', '.join(self.presets)}")
        return self.presets[preset].replace(**overrides)


LEARNERS: dict[str, LearnerSpec] = {
    "chaotic": LearnerSpec(ChaoticActorCritic, chaotic_config.AgentConfig, chaotic_config.PRESETS,
                           earlier_values=chaotic_config.EARLIER_VALUES),
    "noise": LearnerSpec(NoiseActorCritic, noise_config.NoiseConfig, noise_config.PRESETS),
    "td3_cbrl": LearnerSpec(lambda *args, **kwargs: _td3_cbrl_class()(*args, **kwargs),
                            td3_cbrl_config.TD3CBRLConfig, td3_cbrl_config.PRESETS),
}


def _td3_cbrl_class() -> type:
    """TD3CBRL, imported when first built: it needs JAX and optax (the `td3` extra), which
    the rest of the package does not."""
    try:
        from chaos_mj.learners.td3_cbrl.learner import TD3CBRL
    except ImportError as exc:
        if exc.name not in ("jax", "jaxlib", "optax", "threadpoolctl"):
            raise
        raise UserError("td3_cbrl needs the td3 extra: pip install '.[td3]'") from None
    return TD3CBRL


def learner_spec(name: str) -> LearnerSpec:
    if name not in LEARNERS:
        raise UserError(f"unknown agent {name!r}; known agents: {', '.join(LEARNERS)}")
    return LEARNERS[name]


def sizes_from_specs(observation_spec, action_spec) -> tuple[int, int]:
    """(n_inputs, n_outputs): the flat observation's length and the action's, from dm_env
    specs (an observation spec may be one array spec or a mapping of them)."""
    specs = observation_spec.values() if hasattr(observation_spec, "values") else [observation_spec]
    n_inputs = sum(int(np.prod(spec.shape)) for spec in specs)
    return n_inputs, int(np.prod(action_spec.shape))


def bounds_from_spec(action_spec) -> tuple[np.ndarray, np.ndarray] | None:
    """(minimum, maximum) of a bounded dm_env action spec, flat, one entry per action
    component; None for an unbounded spec (the learners then use [-0.5, 0.5])."""
    if not (hasattr(action_spec, "minimum") and hasattr(action_spec, "maximum")):
        return None
    shape = tuple(action_spec.shape)
    return tuple(np.broadcast_to(np.asarray(b, dtype=np.float64), shape).reshape(-1)
                 for b in (action_spec.minimum, action_spec.maximum))


def build_learner(name: str, config, observation_spec, action_spec, seed: int):
    """The learner `name` with `config`, sized for a task's observation and action specs, and
    given the action spec's bounds if it has them."""
    n_inputs, n_outputs = sizes_from_specs(observation_spec, action_spec)
    return learner_spec(name).learner_class(config, n_inputs, n_outputs, seed,
                                            action_bounds=bounds_from_spec(action_spec))
