"""Registry of learners that `chaos-mj train --agent NAME` can run.

Every learner has the same public API as `ChaoticActorCritic` (begin_episode, observe,
state_dict, ...), its own config dataclass (with `from_dict`, `to_dict`, `replace`) and named
presets, so the training loop, checkpoints and every plot work on all of them unchanged.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from chaos_mj.learners.noise import learner as baseline
from chaos_mj.learners.chaotic import config as chaotic_config
from chaos_mj.learners.chaotic.learner import ChaoticActorCritic
from chaos_mj.errors import UserError


@dataclasses.dataclass(frozen=True)
class AgentSpec:
    """A learner class, its config class and its named presets."""

    agent_class: type
    config_class: type
    presets: dict

    def make_config(self, preset: str, overrides: dict[str, Any]):
        if preset not in self.presets:
            raise UserError(f"unknown preset {preset!r}; known presets: {', '.join(self.presets)}")
        return self.presets[preset].replace(**overrides)


AGENTS: dict[str, AgentSpec] = {
    "chaotic": AgentSpec(ChaoticActorCritic, chaotic_config.AgentConfig, chaotic_config.PRESETS),
    "noise": AgentSpec(baseline.NoiseActorCritic, baseline.NoiseConfig, baseline.PRESETS),
}


def agent_spec(name: str) -> AgentSpec:
    if name not in AGENTS:
        raise UserError(f"unknown agent {name!r}; known agents: {', '.join(AGENTS)}")
    return AGENTS[name]
