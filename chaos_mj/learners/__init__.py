"""Learners that `chaos-mj train --agent NAME` can run, and how to build one for a task.

Every learner implements `protocol.Learner` (and the recurrent ones `protocol.ChaosProbe`),
has its own config dataclass (`from_dict`, `to_dict`, `replace`, a docstring per field) and
named presets; one folder each (config, plain-numpy reference of its equations, numba
kernels, the learner class). It is sized from the task's specs, never from task constants.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from chaos_mj.errors import UserError
from chaos_mj.learners.chaotic import config as chaotic_config
from chaos_mj.learners.chaotic.learner import ChaoticActorCritic
from chaos_mj.learners.noise import learner as noise_learner
from chaos_mj.learners.protocol import ChaosProbe, Learner

__all__ = ["LEARNERS", "ChaosProbe", "Learner", "LearnerSpec", "build_learner", "learner_spec",
           "sizes_from_specs"]


@dataclasses.dataclass(frozen=True)
class LearnerSpec:
    """A learner class, its config class and its named presets."""

    learner_class: type
    config_class: type
    presets: dict

    def make_config(self, preset: str, overrides: dict[str, Any]):
        if preset not in self.presets:
            raise UserError(f"unknown preset {preset!r}; known presets: {', '.join(self.presets)}")
        return self.presets[preset].replace(**overrides)


LEARNERS: dict[str, LearnerSpec] = {
    "chaotic": LearnerSpec(ChaoticActorCritic, chaotic_config.AgentConfig, chaotic_config.PRESETS),
    "noise": LearnerSpec(noise_learner.NoiseActorCritic, noise_learner.NoiseConfig,
                         noise_learner.PRESETS),
}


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


def build_learner(name: str, config, observation_spec, action_spec, seed: int):
    """The learner `name` with `config`, sized for a task's observation and action specs."""
    n_inputs, n_outputs = sizes_from_specs(observation_spec, action_spec)
    return learner_spec(name).learner_class(config, n_inputs, n_outputs, seed)
