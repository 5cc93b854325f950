"""Every number TD3-CBRL uses: the reservoir, the readout, the twin critics and TD3's rates.

`TD3CBRLConfig` is a frozen dataclass like the other learners' configs (a docstring per
field); its defaults are the ``"default"`` preset, and ``"td3_sizes"`` is the same with
TD3's network sizes. Where a field says "TD3", the value is TD3's published one (Fujimoto,
van Hoof & Meger 2018, and their reference code); "choice" marks a value chosen here. The
TD3-CBRL paper's own values could not be read (docs/td3_cbrl.md, "Sizes and rates"), so
there is no separate "paper" preset.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from chaos_mj.errors import UserError
from chaos_mj.learners.config import ConfigFields, choose_preset

__all__ = ["PRESETS", "TD3CBRLConfig", "preset"]


@dataclasses.dataclass(frozen=True)
class TD3CBRLConfig(ConfigFields):
    """Hyper-parameters of the reservoir, the actor readout, the twin critics and TD3."""

    LABEL = "td3_cbrl agent config"

    # --- reservoir: fixed random echo-state network, n_inputs -> n_reservoir ---
    n_reservoir: int = 256
    """Reservoir neurons. Choice (a common ESN size; the paper's value could not be read)."""

    spectral_radius: float = 2.0
    """rho: W_rec is drawn N(0, 1) and scaled to this spectral radius, then never trained.
    The chaos strength (the paper varies it). Choice: 2.0, where the reservoir driven by a
    reach_avoid observation is chaotic (largest exponent +0.09; at 1.5, -0.005: see
    docs/td3_cbrl.md)."""

    leak_rate: float = 1.0
    """a in x_t = (1 - a) x_{t-1} + a tanh(W_rec x_{t-1} + W_in s_t + b), in (0, 1]; 1 is
    the plain ESN. Choice."""

    input_scale: float = 0.3
    """W_in ~ U[-w, w] (fixed). Choice: 0.3; at 1 the lit sensor cells saturate the
    reservoir and quench its chaos (largest exponent -0.05 at rho 2)."""

    bias_scale: float = 0.1
    """Reservoir biases b ~ U[-w, w] (fixed); non-zero so that x = 0 is not a fixed point of
    an empty observation. Choice."""

    reset_reservoir_each_episode: bool = False
    """If true, x = 0 at every episode start; by default the reservoir runs on across
    episodes, as the other learners' hidden states do."""

    # --- actor readout and twin critics (TD3) ---
    actor_hidden: int = 64
    """Hidden ReLU units of the actor readout mu(x) = tanh(W2 relu(W1 x + b1) + b2); 0 makes
    it linear, mu(x) = tanh(W1 x + b1). Choice: 64 (TD3's reference code: 256, the
    ``td3_sizes`` preset); on reach_avoid seed 0 both learn in about the same env steps,
    and 64 takes a quarter of the time per step (docs/td3_cbrl.md)."""

    critic_hidden: int = 64
    """Hidden ReLU units of each critic's two layers, Q(s, a). Choice: 64, as actor_hidden
    (TD3's reference code: 256)."""

    actor_lr: float = 3e-4
    """Adam learning rate of the actor readout. TD3's reference code: 3e-4."""

    critic_lr: float = 3e-4
    """Adam learning rate of the twin critics. TD3's reference code: 3e-4."""

    gamma: float = 0.99
    """Discount factor of the critics' target. TD3: 0.99."""

    target_rate: float = 0.005
    """tau of the target networks' soft update, theta' <- tau theta + (1 - tau) theta'. TD3:
    0.005."""

    policy_delay: int = 2
    """Critic updates per actor (and target) update. TD3: 2."""

    policy_noise: float = 0.2
    """Std of the target-policy smoothing noise on mu'(x'), in units of the action's
    half-range ([-1, 1] inside the learner). TD3: 0.2. Drawn only in learning, never when
    acting."""

    noise_clip: float = 0.5
    """The smoothing noise is clipped to [-c, c]. TD3: 0.5."""

    batch_size: int = 64
    """Transitions per minibatch. Choice: 64, as actor_hidden (TD3's reference code: 256)."""

    buffer_size: int = 50_000
    """Replay buffer capacity in states (about as many transitions; the oldest overwritten).
    Choice: TD3 keeps 1e6, but every row carries a reservoir state and the filled rows go
    in every checkpoint (float32): on reach_avoid a full buffer is 50 000 x 1.6 kB = 81 MB."""

    warmup_steps: int = 1000
    """Transitions in the buffer before the first update. No random actions in the
    meantime: the reservoir's chaos explores from the first step. Choice (TD3's code acts
    at random for its first 25 000 steps)."""

    updates_per_step: int = 1
    """Critic updates after each stored transition. TD3: 1."""

    # ------------------------------------------------------------------
    def validate(self) -> "TD3CBRLConfig":
        """Raise `UserError` naming the first bad field; return self so calls can chain."""
        self.check_fields()
        self.check_ranges(positive_ints=("n_reservoir", "critic_hidden", "policy_delay",
                                         "batch_size", "buffer_size", "updates_per_step"))
        if self.actor_hidden < 0:
            raise UserError(f"actor_hidden must be >= 0, got {self.actor_hidden}")
        if self.warmup_steps < 0:
            raise UserError(f"warmup_steps must be >= 0, got {self.warmup_steps}")
        if not 0.0 < self.leak_rate <= 1.0:
            raise UserError(f"leak_rate must lie in (0, 1], got {self.leak_rate}")
        if not 0.0 < self.target_rate <= 1.0:
            raise UserError(f"target_rate must lie in (0, 1], got {self.target_rate}")
        for name in ("actor_lr", "critic_lr"):
            if not getattr(self, name) > 0.0:
                raise UserError(f"{name} must be > 0, got {getattr(self, name)}")
        self.check_ranges(non_negative=("spectral_radius", "input_scale", "bias_scale",
                                        "policy_noise", "noise_clip"),
                          unit_interval=("gamma",))
        return self


PRESETS: dict[str, TD3CBRLConfig] = {
    # TD3's published rates, 64-unit networks, the reservoir's values chosen (docs/td3_cbrl.md).
    "default": TD3CBRLConfig(),
    # The same with TD3's published sizes: 256-unit networks, minibatches of 256.
    "td3_sizes": TD3CBRLConfig(actor_hidden=256, critic_hidden=256, batch_size=256),
}


def preset(name: str, **overrides: Any) -> TD3CBRLConfig:
    """The named preset with `overrides` applied, validated."""
    return choose_preset(PRESETS, "td3_cbrl agent preset", name, overrides)
