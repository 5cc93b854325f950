"""The learner: a chaotic actor (ChNN) with causality traces, and a layered TD critic.

It sees an observation vector and returns an action vector; it knows nothing of MuJoCo. The
equations are `chaos_mj.learners.chaotic.reference` (plain numpy, the specification); the
arithmetic runs in `chaos_mj.learners.chaotic.kernels` (numba, one call per step). This
module holds the arrays, builds the initial weights, and saves/restores everything.

Actions: the network outputs o_t lie in (-0.5, 0.5). With the default action bounds
[-0.5, 0.5] (those of the reach_avoid task) the action is o_t itself; with other bounds
[low, high] (finite, per output) it is o_t mapped linearly onto them,
a_t = low + (o_t + 0.5) (high - low). Learning only ever sees o_t.

Randomness: every weight is drawn at construction from ``np.random.default_rng(seed)``, a
local generator that is then dropped. After construction the learner never draws a random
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

from chaos_mj.learners import shared_kernels
from chaos_mj.learners.chaotic import kernels
from chaos_mj.learners.chaotic.config import AgentConfig
from chaos_mj.learners.chaotic.kernels import ChaoticActor, ChaoticParams
from chaos_mj.learners.recurrent import RecurrentActorCritic

TARGET_OF = {"target_W_in": "critic_W_in", "target_b_in": "critic_b_in",
             "target_w_out": "critic_w_out", "target_b_out": "critic_b_out"}
"""The target critic's arrays -> the critic's arrays they follow."""


class ChaoticActorCritic(RecurrentActorCritic):
    """Actor: n_inputs -> n_hidden recurrent chaotic units -> n_outputs; critic: layered net.

    Public read-outs after each step: `last_td`, `last_value` (critic's V of the latest
    observation: after the update when the agent acted on it, before it on the last step),
    `last_output_change` (mean |o_t - o_{t-1}|), `hidden` (copy of x), `hidden_outputs`
    (read-only x), `outputs` (copy of o), `last_action`, `in_episode`. `value` is the cached
    V(s_t) that the next TD subtracts. Arrays: `actor` (W_in, b_in, W_fb, W_out, b_out,
    traces C_in, c_b_in, C_out, c_b_out, state u, x, o, refractory record R, the latest step's
    inputs s_last and x_before, the target critic's weights target_W_in, target_b_in,
    target_w_out, target_b_out, not kept up to date at critic_target_rate 1, where the target
    is the critic) and `critic`, also readable by name.
    """

    ACTOR = ChaoticActor
    # Scalars kept as 0-d arrays in the state dict. `value` is the cached V(s_t) of the last
    # observation acted on, needed by the next TD; `in_episode` is 1.0 between begin and last;
    # `target_value` is the target critic's V_T of that observation, for the actor's TD.
    SCALARS = ("value", "last_td", "last_value", "last_output_change", "in_episode",
               "target_value")
    EPISODE_BUFFERS = ("C_in", "c_b_in", "C_out", "c_b_out",
                       "elig_W_in", "elig_b_in", "elig_w_out", "elig_b_out")
    HIDDEN_BUFFERS = ("u", "x", "o", "R")

    def __init__(self, config: AgentConfig, n_inputs: int, n_outputs: int, seed: int,
                 action_bounds=None):
        """`action_bounds`: (low, high), numbers or one per output; default (-0.5, 0.5)."""
        super().__init__(config, n_inputs, n_outputs, seed, action_bounds)
        self._leak = 1.0 / config.tau
        self._params = ChaoticParams(
            leak=self._leak, decay=config.gamma * config.critic_lambda,
            critic_value_offset=config.critic_value_offset, actor_eta=config.actor_eta,
            actor_bias_eta_scale=config.actor_bias_eta_scale, critic_eta=config.critic_eta,
            critic_bias_eta_scale=config.critic_bias_eta_scale, gamma=config.gamma,
            refractoriness=config.refractoriness, refractory_decay=config.refractory_decay,
            actor_output_eta_scale=config.actor_output_eta_scale,
            sensitivity_eta=config.sensitivity_eta, sensitivity_floor=config.sensitivity_floor,
            sensitivity_floor_eta=config.sensitivity_floor_eta,
            sensitivity_better_scale=config.sensitivity_better_scale,
            critic_negative_td_scale=config.critic_negative_td_scale,
            critic_target_rate=config.critic_target_rate,
            target_follows_goal=float(config.critic_target_follows_goal),
            actor_value_max=float(config.actor_value_max))
        self.target_value = 0.0
        # With refractoriness the dynamics' state is (u, R); without it R stays 0 and is not
        # part of the state. Either way the Lyapunov measures perturb u alone, as the paper.
        self._refractory = config.refractoriness != 0.0
        self._outputs_are_actions = bool(np.all(self.action_low == -0.5)
                                         and np.all(self.action_high == 0.5))

    def _extra_shapes(self) -> dict[str, tuple[int, ...]]:
        n_in, n_h, n_out = self.n_inputs, self.config.n_hidden, self.n_outputs
        n_c = self.config.n_critic_hidden
        return {"C_in": (n_h, n_in), "c_b_in": (n_h,), "C_out": (n_out, n_h), "c_b_out": (n_out,),
                "R": (n_h,), "s_last": (n_in,), "x_before": (n_h,),
                "target_W_in": (n_c, n_in), "target_b_in": (n_c,), "target_w_out": (n_c,),
                "target_b_out": (1,)}

    def _shape_initial_weights(self, arrays, rng) -> None:
        """The target critic starts with the critic's hidden layer and a zero read-out, V_T = 0
        (nothing drawn): the actor first learns on the rewards alone, TD^T = r, where the drawn
        critic's values would be noise to it; with critic_target_starts_as_critic, with the
        critic's read-out too (V_T = V). W_out[k] = sqrt(rho) z_0 + sqrt(1 - rho) W_out[k]
        (rho = output_weight_correlation, z_0 ~ U[-w, w] drawn after every other weight;
        nothing is drawn at rho = 0)."""
        # The hidden layer always; the read-out only if the target starts as the critic (else
        # target_w_out and target_b_out stay 0).
        copied = (TARGET_OF if self.config.critic_target_starts_as_critic
                  else {key: TARGET_OF[key] for key in ("target_W_in", "target_b_in")})
        for target, critic in copied.items():
            arrays[target][...] = arrays[critic]
        rho, scale = self.config.output_weight_correlation, self.config.output_weight_scale
        if rho == 0.0:
            return
        shared_row = rng.uniform(-scale, scale, size=arrays["W_out"].shape[1])
        arrays["W_out"][...] = np.sqrt(rho) * shared_row + np.sqrt(1.0 - rho) * arrays["W_out"]

    # ------------------------------------------------------------------ acting and learning
    def begin_episode(self, obs) -> np.ndarray:
        """Start an episode on obs0: reset traces and critic eligibility (and the hidden state
        if `reset_hidden_each_episode`), act on obs0, cache V(obs0). Returns the action."""
        s = self._as_observation(obs)
        self._reset_for_episode()
        value, target_value, change = kernels.act_and_evaluate_flat(*self._flat(), s)
        self._episode_begun(value, change)
        self.target_value = target_value
        return self._emit(self.o)

    def observe(self, reward: float, obs, discount: float, last: bool, learn: bool = True):
        """The environment's answer to the last action: TD, learn, act on obs (unless last).

        1) TD = reward + gamma * discount * V(obs) - V(previous obs), current critic weights;
        2) if learn: actor W += eta * TD^T * C (current traces; TD^T the target critic's
           TD, or that of max(V, V_T) with actor_value_max, TD itself at critic_target_rate
           1), critic w += eta_c * TD * e, and the target follows the critic (with
           critic_target_follows_goal only after a positive reward);
        3) if not last: act on obs, cache V(obs) (updated critic) and return the action;
           if last: end the episode and return None.
        discount: 0 at a true terminal (goal), 1 otherwise (a time-limit cut still bootstraps).
        """
        self._check_in_episode()
        s = self._as_observation(obs)
        td, value_next, new_value, new_target_value, change = kernels.observe_step_flat(
            *self._flat(), self.value, self.target_value, float(reward), s, float(discount),
            bool(last), bool(learn))
        if not self._observed(td, last, value_next, new_value, change):
            return None
        self.target_value = new_target_value
        return self._emit(self.o)

    def _emit(self, o: np.ndarray) -> np.ndarray:
        """The action of outputs o: o itself (a copy) at bounds [-0.5, 0.5], else
        low + (o + 0.5) (high - low)."""
        if self._outputs_are_actions:
            return o.copy()
        return self.action_low + (o + 0.5) * (self.action_high - self.action_low)

    @property
    def last_action(self) -> np.ndarray:
        """The latest action: the outputs o_t, mapped onto the action bounds."""
        return self._emit(self.o)

    # ------------------------------------------------------------------ dynamics (Lyapunov)
    def hidden_state(self) -> np.ndarray:
        """Copy of the state of the recurrent dynamics: u (n_hidden floats), or (u, R)
        (2 n_hidden) with refractoriness, R being part of what the next step depends on."""
        if not self._refractory:
            return super().hidden_state()
        return np.concatenate([self.u, self.R])

    def _as_state(self, state) -> np.ndarray:
        if not self._refractory:
            return super()._as_state(state)
        v = np.ascontiguousarray(state, dtype=np.float64)
        if v.shape != (2 * self.u.shape[0],):
            raise ValueError(f"state must have shape ({2 * self.u.shape[0]},) (u, R), "
                             f"got {v.shape}")
        return v

    def set_hidden_state(self, state) -> None:
        """Set the state (u, and R with refractoriness) and x = f(u) with it."""
        if not self._refractory:
            return super().set_hidden_state(state)
        v = np.array(state, dtype=np.float64)
        n = self.u.shape[0]
        if v.shape != (2 * n,) or not np.all(np.isfinite(v)):
            raise ValueError(f"hidden state must be {2 * n} finite floats (u, R)")
        super().set_hidden_state(v[:n])
        self.R[:] = v[n:]

    def dynamics_step(self, obs, state) -> tuple[np.ndarray, np.ndarray]:
        """PURE actor step from `state` (as hidden_state()) on obs: (next state, output o).
        Changes nothing in the learner; from hidden_state() it gives exactly what acting on
        obs gives."""
        if not self._refractory:
            return super().dynamics_step(obs, state)
        v, n = self._as_state(state), self.u.shape[0]
        u, R, o = kernels.dynamics_flat(tuple(self.actor), tuple(self._params),
                                        self._as_observation(obs), v[:n], v[n:])
        return np.concatenate([u, R]), o

    def action_from_state(self, state) -> np.ndarray:
        """The action the state emits: o = f(W_out f(u) + b_out), mapped as `_emit` does."""
        if not self._refractory:
            return super().action_from_state(state)
        u = self._as_state(state)[:self.u.shape[0]]
        return self._emit(shared_kernels.output_of_state(self.actor, u))

    # ------------------------------------------------------------------ saving
    def state_dict(self) -> dict[str, np.ndarray]:
        """Copies of every array and cached scalar; loading it resumes bit-identically.

        The config is not included (save `config.to_dict()` next to it). At
        critic_target_rate 1 the target critic is the critic, and is written as its copy."""
        d = self._state_arrays()
        if self.config.critic_target_rate == 1.0:
            d.update({key: d[critic].copy() for key, critic in TARGET_OF.items()},
                     target_value=d["value"].copy())
        return d

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore from `state_dict()`; keys, shapes and finiteness are checked first, so a bad
        dict raises UserError and leaves the agent unchanged."""
        # Saved before refractoriness or sensitivity learning existed, when these stayed 0;
        # before the target critic existed, when the actor learned on the critic itself.
        added = {"R": self.config.n_hidden, "x_before": self.config.n_hidden,
                 "s_last": self.n_inputs}
        d = {**{key: np.zeros(n) for key, n in added.items() if key not in d}, **d}
        for key, followed in {**TARGET_OF, "target_value": "value"}.items():
            if key not in d and followed in d:
                d[key] = d[followed]
        arrays = self._checked_state(d)
        self._assign_state(arrays)
        self.target_value = float(arrays["target_value"])
