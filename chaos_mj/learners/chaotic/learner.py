"""The learner: a chaotic actor (ChNN) with causality traces, and a layered TD critic.

It sees an observation vector and returns an action vector in (-0.5, 0.5); it knows nothing
of MuJoCo. All the arithmetic lives in `chaos_mj.kernels` (one numba call per step); this
module holds the arrays, builds the initial weights, and saves/restores everything.

Randomness: every weight is drawn at construction from ``np.random.default_rng(seed)``, a
local generator that is then dropped. After construction the agent never draws a random
number: its exploration is the network's own chaotic dynamics (Shibata & Goto, RLDM 2017).

Typical loop::

    agent = ChaoticActorCritic(config, n_inputs=144, n_outputs=2, seed=0)
    action = agent.begin_episode(obs)
    while action is not None:
        obs, reward, discount, last = env_step(action)
        action = agent.observe(reward, obs, discount, last)
"""

from __future__ import annotations

import numpy as np

from chaos_mj.learners.chaotic import kernels
from chaos_mj.learners.recurrent import RecurrentActorCritic
from chaos_mj.learners.chaotic.config import AgentConfig

# Arrays of the agent, by role. Their names are the keys of `state_dict()`.
_ACTOR_WEIGHTS = ("W_in", "b_in", "W_fb", "W_out", "b_out")
_ACTOR_TRACES = ("C_in", "c_b_in", "C_out", "c_b_out")
_ACTOR_STATE = ("u", "x", "o")  # internal state, hidden outputs, previous outputs
_CRITIC_WEIGHTS = ("critic_W_in", "critic_b_in", "critic_w_out", "critic_b_out")
_CRITIC_ELIGIBILITY = ("elig_W_in", "elig_b_in", "elig_w_out", "elig_b_out")
_ARRAYS = _ACTOR_WEIGHTS + _ACTOR_TRACES + _ACTOR_STATE + _CRITIC_WEIGHTS + _CRITIC_ELIGIBILITY
# Scalars kept as 0-d arrays in the state dict. `value` is the cached V(s_t) of the last
# observation acted on, needed by the next TD; `in_episode` is 1.0 between begin and last.
_SCALARS = ("value", "last_td", "last_value", "last_output_change", "in_episode")


class ChaoticActorCritic(RecurrentActorCritic):
    """Actor: n_inputs -> n_hidden recurrent chaotic units -> n_outputs; critic: layered net.

    Public read-outs after each step: `last_td`, `last_value` (critic's V of the latest
    observation: after the update when the agent acted on it, before it on the last step),
    `last_output_change` (mean |o_t - o_{t-1}|), `hidden` (copy of x), `outputs` (copy of o),
    `in_episode`. `value` is the cached V(s_t) that the next TD subtracts.
    """

    ARRAYS = _ARRAYS
    SCALARS = _SCALARS
    EPISODE_BUFFERS = _ACTOR_TRACES + _CRITIC_ELIGIBILITY

    def __init__(self, config: AgentConfig, n_inputs: int, n_outputs: int, seed: int):
        config.validate()
        self.check_sizes(n_inputs, n_outputs, seed)
        self.config = config
        self.n_inputs = int(n_inputs)
        self.n_outputs = int(n_outputs)
        self._leak = 1.0 / config.tau
        self._decay = config.gamma * config.critic_lambda
        self._init_arrays(seed)
        self.value = 0.0
        self.last_td = 0.0
        self.last_value = 0.0
        self.last_output_change = 0.0
        self.in_episode = False

    # ------------------------------------------------------------------ construction
    def _init_arrays(self, seed: int) -> None:
        """Draw all weights from one local generator, in a fixed order; zero the rest.

        Order: W_in, W_fb, W_out, critic W_in, critic w_out (all biases start at 0).
        """
        cfg, n_in, n_h, n_out, n_c = (
            self.config,
            self.n_inputs,
            self.config.n_hidden,
            self.n_outputs,
            self.config.n_critic_hidden,
        )
        rng = np.random.default_rng(seed)  # local: the agent keeps no generator

        def uniform(scale, shape):
            return rng.uniform(-scale, scale, size=shape)

        drawn = {
            "W_in": uniform(cfg.input_weight_scale, (n_h, n_in)),
            "W_fb": uniform(cfg.feedback_weight_scale, (n_h, n_h)),  # never trained
            "W_out": uniform(cfg.output_weight_scale, (n_out, n_h)),
            "critic_W_in": uniform(cfg.critic_input_weight_scale, (n_c, n_in)),
            "critic_w_out": uniform(cfg.critic_output_weight_scale, n_c),
        }
        for name, shape in self._array_shapes().items():
            # Column-major, so the kernels' inner loops run over contiguous memory; indexing
            # is unchanged (W[j, i] is the weight from i to j).
            array = np.zeros(shape, order="F")
            if name in drawn:
                array[...] = drawn[name]
            setattr(self, name, array)

    def _array_shapes(self) -> dict[str, tuple[int, ...]]:
        n_in, n_h, n_out = self.n_inputs, self.config.n_hidden, self.n_outputs
        n_c = self.config.n_critic_hidden
        return {
            "W_in": (n_h, n_in), "b_in": (n_h,), "W_fb": (n_h, n_h),
            "W_out": (n_out, n_h), "b_out": (n_out,),
            "C_in": (n_h, n_in), "c_b_in": (n_h,), "C_out": (n_out, n_h), "c_b_out": (n_out,),
            "u": (n_h,), "x": (n_h,), "o": (n_out,),
            "critic_W_in": (n_c, n_in), "critic_b_in": (n_c,),
            "critic_w_out": (n_c,), "critic_b_out": (1,),
            "elig_W_in": (n_c, n_in), "elig_b_in": (n_c,),
            "elig_w_out": (n_c,), "elig_b_out": (1,),
        }  # fmt: skip

    # ------------------------------------------------------------------ acting and learning
    def begin_episode(self, obs) -> np.ndarray:
        """Start an episode on obs0: reset traces and critic eligibility (and the hidden state
        if `reset_hidden_each_episode`), act on obs0, cache V(obs0). Returns the action."""
        s = self._as_observation(obs)
        self._reset_for_episode()
        value, change = kernels.act_and_evaluate(*self._kernel_arrays(), *self._act_params(), s)
        self._episode_begun(value, change)
        return self.o.copy()

    def observe(self, reward: float, obs, discount: float, last: bool, learn: bool = True):
        """The environment's answer to the last action: TD, learn, act on obs (unless last).

        1) TD = reward + gamma * discount * V(obs) - V(previous obs), current critic weights;
        2) if learn: actor W += eta * TD * C (current traces), critic w += eta_c * TD * e;
        3) if not last: act on obs, cache V(obs) (updated critic) and return the action;
           if last: end the episode and return None.
        discount: 0 at a true terminal (goal), 1 otherwise (a time-limit cut still bootstraps).
        """
        self._check_in_episode()
        s = self._as_observation(obs)
        td, value_next, new_value, change = kernels.observe_step(
            *self._kernel_arrays(),
            *self._act_params(),
            self.config.actor_eta,
            self.config.actor_bias_eta_scale,
            self.config.critic_eta,
            self.config.critic_bias_eta_scale,
            self.config.gamma,
            self.value,
            float(reward),
            s,
            float(discount),
            bool(last),
            bool(learn),
        )
        if not self._observed(td, last, value_next, new_value, change):
            return None
        return self.o.copy()

    def _act_params(self) -> tuple[float, float, float]:
        return self._leak, self._decay, self.config.critic_value_offset

    # ------------------------------------------------------------------ saving
    def state_dict(self) -> dict[str, np.ndarray]:
        """Copies of every array and cached scalar; loading it resumes bit-identically.

        The config is not included (save `config.to_dict()` next to it)."""
        return self._state_arrays()

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore from `state_dict()`; keys, shapes and finiteness are checked first, so a bad
        dict raises UserError and leaves the agent unchanged."""
        self._assign_state(self._checked_state(d))
