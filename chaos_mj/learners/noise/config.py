"""Every number the noise-driven baseline uses: sizes, weight scales, noise, rates, BPTT.

`NoiseConfig` is a frozen dataclass like the chaotic learner's `AgentConfig` (each field
documented by the string literal under it); its defaults are the ``"default"`` preset.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from chaos_mj.errors import UserError
from chaos_mj.learners.config import ConfigFields, choose_preset

__all__ = ["PRESETS", "NoiseConfig", "field_docs", "preset"]


@dataclasses.dataclass(frozen=True)
class NoiseConfig(ConfigFields):
    """Hyper-parameters of the noise-driven actor and its layered critic."""

    LABEL = "noise agent config"

    # --- actor: recurrent, NOT chaotic, n_inputs -> n_hidden -> n_outputs ---
    n_hidden: int = 100
    """Hidden (recurrent) neurons of the actor. Same as the chaotic learner: 100."""

    feedback_weight_scale: float = 0.5
    """a: recurrent weights W_fb ~ U[-a, a]. Small, so the hidden dynamics are not chaotic
    (Lyapunov exponent < 0; chaos sets in near a = 1.1). 0 makes the actor feed-forward."""

    input_weight_scale: float = 0.5
    """Initial actor input weights W_in ~ U[-w, w] (trained)."""

    output_weight_scale: float = 1.0
    """Initial actor output weights W_out ~ U[-w, w] (trained)."""

    noise_sigma: float = 0.2
    """Standard deviation of the Gaussian exploration noise added to each output. METHOD.md
    sec. 4: 0.2."""

    actor_eta: float = 1.0
    """Actor learning rate: W += actor_eta * TD * d(n . o)/dW, n = the noise. METHOD.md
    sec. 4: 1 (the gradient carries the noise, ~0.2, and f' <= 0.25 per layer)."""

    bptt_steps: int = 1
    """Steps the actor's gradient is back-propagated through the recurrent layer (truncated
    BPTT within the episode). 1: one-step gradient, x_{t-1} treated as a constant."""

    train_feedback: bool = False
    """If true, BPTT trains the feedback weights W_fb too. Default false, as in the chaotic
    learner (only input->hidden and hidden->output connections learn)."""

    # --- critic: the chaotic learner's layered net, n_inputs -> n_critic_hidden -> 1 ---
    n_critic_hidden: int = 10
    """Hidden neurons of the critic. Paper: 10."""

    critic_input_weight_scale: float = 0.5
    """Initial critic input->hidden weights ~ U[-w, w]."""

    critic_output_weight_scale: float = 0.5
    """Initial critic hidden->value weights ~ U[-w, w]."""

    critic_eta: float = 0.3
    """Critic learning rate: w += critic_eta * TD_t * e_t."""

    critic_lambda: float = 0.9
    """lambda of the critic's TD(lambda) eligibility, in [0, 1] (as the chaotic default)."""

    critic_value_offset: float = 0.0
    """Constant added to the critic's linear output."""

    # --- reinforcement learning ---
    gamma: float = 0.97
    """Discount factor in TD_t = r_{t+1} + gamma * discount * V(s_{t+1}) - V(s_t)."""

    reset_hidden_each_episode: bool = False
    """If true, the actor's hidden state is zeroed at every episode start (it carries over by
    default, as in the chaotic learner)."""

    # ------------------------------------------------------------------
    def validate(self) -> "NoiseConfig":
        """Raise `UserError` naming the first bad field; return self so calls can chain."""
        self.check_fields()
        self.check_ranges(positive_ints=("n_hidden", "n_critic_hidden", "bptt_steps"))
        if self.bptt_steps > 1000:
            raise UserError(f"bptt_steps must be <= 1000, got {self.bptt_steps}")
        self.check_ranges(
            non_negative=("feedback_weight_scale", "input_weight_scale", "output_weight_scale",
                          "noise_sigma", "actor_eta", "critic_input_weight_scale",
                          "critic_output_weight_scale", "critic_eta"),
            unit_interval=("gamma", "critic_lambda"),
        )
        return self


def field_docs() -> dict[str, str]:
    """{field: docstring} of NoiseConfig."""
    return NoiseConfig.field_docs()


PRESETS: dict[str, NoiseConfig] = {
    # METHOD.md sec. 4's conventional learner: one-step gradient, sigma 0.2, eta 1.
    "default": NoiseConfig(),
    # Paper Fig. 4(a): the same with back-propagation through time (10 steps).
    "bptt": NoiseConfig(bptt_steps=10),
}


def preset(name: str, **overrides: Any) -> NoiseConfig:
    """The named preset with `overrides` applied, validated."""
    return choose_preset(PRESETS, "noise agent preset", name, overrides)
