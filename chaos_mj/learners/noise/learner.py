"""The conventional baseline: a NON-chaotic recurrent actor explored by external noise.

Shibata & Goto (RLDM 2017), Fig. 4(a), "our conventional works": a random number rnd_k is
added to each actor output, and the actor is trained by back-propagation (through time) with
rnd_k * TD as the error of output k. Here:

    hidden  u_t = W_in s_t + b_in + W_fb x_{t-1},   x_t = f(u_t)   (no leak; W_fb small, so
            the hidden dynamics contract: Lyapunov exponent < 0)
    output  o_t = f(W_out x_t + b_out)               in (-0.5, 0.5)
    action  a_t = clip(o_t + n_t, -0.5, 0.5),   n_t ~ N(0, noise_sigma) per output
    actor   W += actor_eta * TD_t * d(n_t . o_t)/dW
    critic  exactly the chaotic learner's layered TD(lambda) critic (same kernels).

d(n . o_t)/dW is back-propagated from the outputs through x_t and, for bptt_steps > 1,
through the recurrent layer into the bptt_steps - 1 earlier steps of the episode (truncated
BPTT; the hidden state before the window is a constant). bptt_steps = 1 is the one-step
gradient: x_{t-1} is treated as a constant. The gradient is taken at the weights that
produced a_t, which are the current ones when TD_t arrives (the actor learns only then).

Randomness: the initial weights are drawn like `ChaoticActorCritic`'s, from
``np.random.default_rng(seed)`` in the same order (so a seed gives the same critic and the
same weight pattern, only W_fb scaled down); the noise comes from the agent's own generator,
seeded from ``SeedSequence(seed).spawn(1)``, whose state is part of `state_dict()`: a
resumed run continues bit-identically.

Public API: the same as `chaos_mj.agent.ChaoticActorCritic` (begin_episode, observe,
last_td, last_value, last_output_change, hidden, outputs, dynamics_step, hidden_state,
set_hidden_state, copy, state_dict, load_state_dict, weights_finite, critic_value), plus
`action` (the last action, noise included), `exploration` (its noise n_t) and
`exploration_gradient()` (d(n . o)/dW of the last action, for checks).

The error is the random number itself, as in the paper, not the clipped a_t - o_t: near a
saturated output the clipped deviation has a non-zero mean, and times a biased TD error it
drives the outputs into saturation (seen here: the robot ends up driving backwards).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numba import njit

from chaos_mj.learners.chaotic import kernels
from chaos_mj.learners.recurrent import RecurrentActorCritic
from chaos_mj.learners.chaotic.config import ConfigFields
from chaos_mj.errors import UserError


# ============================================================================= config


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
    if name not in PRESETS:
        raise UserError(f"unknown noise agent preset {name!r}; known presets: {', '.join(PRESETS)}")
    return PRESETS[name].replace(**overrides)


# ============================================================================= kernels
# Actor kernels of this learner (the critic's are chaos_mj.kernels', shared). Same rules as
# there: fixed summation order, no fastmath, weight matrices column-major.

ACTION_LIMIT = 0.5


@njit(cache=True)
def actor_act(W_in, b_in, W_fb, W_out, b_out, u, x, o, action, exploration,
              past_inputs, past_hidden, n_past, s, noise):
    """Advance the actor one step on s, in place; act with noise; record the BPTT window.

        u, x, o <- forward(s, x_{t-1});   action = clip(o + noise);   exploration = noise
        past_inputs[k] = s_{t-k} (k < K),  past_hidden[k] = x_{t-k} (k <= K)

    Returns (mean_k |o_t - o_{t-1}|, steps now in the window = min(n_past + 1, K)).
    """
    n_hidden = u.shape[0]
    u_new = np.empty(n_hidden)
    x_new = np.empty(n_hidden)
    o_new = np.empty(o.shape[0])
    kernels.actor_forward(W_in, b_in, W_fb, W_out, b_out, 1.0, s, u, x, u_new, x_new, o_new)
    window = past_inputs.shape[0]
    for k in range(window - 1, 0, -1):
        past_inputs[k, :] = past_inputs[k - 1, :]
    for k in range(window, 1, -1):
        past_hidden[k, :] = past_hidden[k - 1, :]
    past_inputs[0, :] = s
    past_hidden[1, :] = x
    past_hidden[0, :] = x_new
    change = 0.0
    for k in range(o.shape[0]):
        change += abs(o_new[k] - o[k])
        action[k] = min(max(o_new[k] + noise[k], -ACTION_LIMIT), ACTION_LIMIT)
        exploration[k] = noise[k]
    u[:] = u_new
    x[:] = x_new
    o[:] = o_new
    return change / o.shape[0], min(n_past + 1, window)


@njit(cache=True)
def backprop_deltas(W_fb, W_out, o, exploration, past_hidden, n_past):
    """Back-propagated errors of J = exploration . o_t (current weights).

        delta_out_k    = e_k f'(o_k)                         (f'(y) = (0.5 + y)(0.5 - y))
        deltas[0, j]   = f'(x_t,j) sum_k W_out[k, j] delta_out_k
        deltas[k+1, j] = f'(x_{t-k-1},j) sum_i W_fb[i, j] deltas[k, i]     (k + 1 < n_past)

    deltas[k] is dJ/du_{t-k}.
    """
    n_out, n_hidden = W_out.shape
    delta_out = np.empty(n_out)
    for k in range(n_out):
        delta_out[k] = exploration[k] * (0.5 + o[k]) * (0.5 - o[k])
    deltas = np.zeros((n_past, n_hidden))
    for j in range(n_hidden):
        total = 0.0
        for k in range(n_out):
            total += W_out[k, j] * delta_out[k]
        x_j = past_hidden[0, j]
        deltas[0, j] = (0.5 + x_j) * (0.5 - x_j) * total
    for k in range(n_past - 1):
        for j in range(n_hidden):  # column j of W_fb is contiguous (column-major)
            total = 0.0
            for i in range(n_hidden):
                total += W_fb[i, j] * deltas[k, i]
            x_j = past_hidden[k + 1, j]
            deltas[k + 1, j] = (0.5 + x_j) * (0.5 - x_j) * total
    return delta_out, deltas


@njit(cache=True)
def add_actor_gradient(scale, delta_out, deltas, past_inputs, past_hidden,
                       W_in, b_in, W_fb, W_out, b_out, with_feedback):
    """W += scale * dJ/dW for every trained connection (W_fb only if with_feedback):

        dJ/dW_out[k, j] = delta_out_k x_t,j            dJ/db_out[k] = delta_out_k
        dJ/dW_in[j, i]  = sum_k deltas[k, j] s_{t-k},i  dJ/db_in[j]  = sum_k deltas[k, j]
        dJ/dW_fb[j, i]  = sum_k deltas[k, j] x_{t-k-1},i
    """
    n_out, n_hidden = W_out.shape
    for j in range(n_hidden):
        x_j = past_hidden[0, j]
        for k in range(n_out):
            W_out[k, j] += scale * delta_out[k] * x_j
    for k in range(n_out):
        b_out[k] += scale * delta_out[k]
    for step in range(deltas.shape[0]):
        for i in range(W_in.shape[1]):
            s_i = past_inputs[step, i]
            if s_i != 0.0:  # sensors are mostly zeros
                for j in range(n_hidden):
                    W_in[j, i] += scale * deltas[step, j] * s_i
        for j in range(n_hidden):
            b_in[j] += scale * deltas[step, j]
        if with_feedback:
            for i in range(n_hidden):
                x_i = past_hidden[step + 1, i]
                for j in range(n_hidden):
                    W_fb[j, i] += scale * deltas[step, j] * x_i


@njit(cache=True)
def actor_learn(W_in, b_in, W_fb, W_out, b_out, o, exploration, past_inputs, past_hidden,
                n_past, rate, with_feedback):
    """Actor update: W += rate * d(n . o_t)/dW, rate = actor_eta * TD_t."""
    delta_out, deltas = backprop_deltas(W_fb, W_out, o, exploration, past_hidden, n_past)
    add_actor_gradient(rate, delta_out, deltas, past_inputs, past_hidden,
                       W_in, b_in, W_fb, W_out, b_out, with_feedback)


@njit(cache=True)
def act_and_evaluate(
    W_in, b_in, W_fb, W_out, b_out, u, x, o, action, exploration, past_inputs, past_hidden,
    Wc_in, bc_in, wc_out, bc_out, e_W_in, e_b_in, e_w_out, e_b_out,
    n_past, decay, offset, s, noise,
):  # fmt: skip
    """Act on s, then V(s) and e <- decay * e + dV(s)/dw. Returns (V(s), mean |do|, n_past)."""
    change, n_past = actor_act(W_in, b_in, W_fb, W_out, b_out, u, x, o, action, exploration,
                               past_inputs, past_hidden, n_past, s, noise)
    h = np.empty(bc_in.shape[0])
    value = kernels.critic_value(Wc_in, bc_in, wc_out, bc_out, offset, s, h)
    kernels.accumulate_critic_gradient(decay, wc_out, h, s, e_W_in, e_b_in, e_w_out, e_b_out)
    return value, change, n_past


@njit(cache=True)
def observe_step(
    W_in, b_in, W_fb, W_out, b_out, u, x, o, action, exploration, past_inputs, past_hidden,
    Wc_in, bc_in, wc_out, bc_out, e_W_in, e_b_in, e_w_out, e_b_out,
    n_past, decay, offset, actor_eta, critic_eta, gamma, train_feedback,
    value, reward, s_next, discount, last, learn, noise,
):  # fmt: skip
    """TD, learn (actor along the last action's noise gradient, critic along e), act on s_next.

    Returns (TD_t, V(s_next) before the update, after it, mean |do|, n_past), like
    `chaos_mj.learners.chaotic.kernels.observe_step`.
    """
    h = np.empty(bc_in.shape[0])
    value_next = kernels.critic_value(Wc_in, bc_in, wc_out, bc_out, offset, s_next, h)
    td = reward + gamma * discount * value_next - value
    if learn:
        actor_learn(W_in, b_in, W_fb, W_out, b_out, o, exploration, past_inputs, past_hidden,
                    n_past, actor_eta * td, train_feedback)
        kernels.critic_learn(Wc_in, bc_in, wc_out, bc_out, e_W_in, e_b_in, e_w_out, e_b_out,
                             critic_eta * td, critic_eta * td)
    if last:
        return td, value_next, value_next, 0.0, n_past
    new_value, change, n_past = act_and_evaluate(
        W_in, b_in, W_fb, W_out, b_out, u, x, o, action, exploration, past_inputs, past_hidden,
        Wc_in, bc_in, wc_out, bc_out, e_W_in, e_b_in, e_w_out, e_b_out,
        n_past, decay, offset, s_next, noise,
    )  # fmt: skip
    return td, value_next, new_value, change, n_past


# ============================================================================= the learner

_ACTOR_WEIGHTS = ("W_in", "b_in", "W_fb", "W_out", "b_out")
_ACTOR_STATE = ("u", "x", "o", "action", "exploration", "past_inputs", "past_hidden")
_CRITIC_WEIGHTS = ("critic_W_in", "critic_b_in", "critic_w_out", "critic_b_out")
_CRITIC_ELIGIBILITY = ("elig_W_in", "elig_b_in", "elig_w_out", "elig_b_out")
_ARRAYS = _ACTOR_WEIGHTS + _ACTOR_STATE + _CRITIC_WEIGHTS + _CRITIC_ELIGIBILITY
_SCALARS = ("value", "last_td", "last_value", "last_output_change", "in_episode", "n_past")
_RNG_KEY = "noise_rng_state"  # PCG64 state as uint64[6]: state hi/lo, inc hi/lo, has_uint32, uinteger


class NoiseActorCritic(RecurrentActorCritic):
    """Actor: n_inputs -> n_hidden recurrent (non-chaotic) units -> n_outputs, plus Gaussian
    noise on the outputs; critic: the chaotic learner's layered TD(lambda) net.

    Read-outs as `ChaoticActorCritic`: `last_td`, `last_value`, `last_output_change` (mean
    |o_t - o_{t-1}| of the network outputs, noise excluded), `hidden`, `outputs` (o_t, noise
    excluded), `in_episode`; and `action` (o_t + noise, clipped: what the robot got).
    """

    ARRAYS = _ARRAYS
    SCALARS = _SCALARS
    EPISODE_BUFFERS = _CRITIC_ELIGIBILITY + ("past_inputs", "past_hidden")

    def __init__(self, config: NoiseConfig, n_inputs: int, n_outputs: int, seed: int):
        config.validate()
        self.check_sizes(n_inputs, n_outputs, seed)
        self.config = config
        self.n_inputs = int(n_inputs)
        self.n_outputs = int(n_outputs)
        self._leak = 1.0  # no leak: the paper's conventional actor
        self._decay = config.gamma * config.critic_lambda
        self._init_arrays(int(seed))
        self._rng = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(1)[0])
        self._no_noise = np.zeros(self.n_outputs)
        self.value = 0.0
        self.last_td = 0.0
        self.last_value = 0.0
        self.last_output_change = 0.0
        self.in_episode = False
        self.n_past = 0

    # ------------------------------------------------------------------ construction
    def _init_arrays(self, seed: int) -> None:
        """Weights from default_rng(seed) in ChaoticActorCritic's order: W_in, W_fb, W_out,
        critic W_in, critic w_out (biases 0); everything else zero."""
        cfg = self.config
        n_in, n_h, n_out, n_c = self.n_inputs, cfg.n_hidden, self.n_outputs, cfg.n_critic_hidden
        rng = np.random.default_rng(seed)

        def uniform(scale, shape):
            return rng.uniform(-scale, scale, size=shape)

        drawn = {
            "W_in": uniform(cfg.input_weight_scale, (n_h, n_in)),
            "W_fb": uniform(cfg.feedback_weight_scale, (n_h, n_h)),
            "W_out": uniform(cfg.output_weight_scale, (n_out, n_h)),
            "critic_W_in": uniform(cfg.critic_input_weight_scale, (n_c, n_in)),
            "critic_w_out": uniform(cfg.critic_output_weight_scale, n_c),
        }
        for name, shape in self._array_shapes().items():
            # Weights column-major like the chaotic learner's (the shared kernels' inner loops
            # run down columns); the BPTT window row-major (its rows are copied whole).
            array = np.zeros(shape, order="C" if name.startswith("past_") else "F")
            if name in drawn:
                array[...] = drawn[name]
            setattr(self, name, array)

    def _array_shapes(self) -> dict[str, tuple[int, ...]]:
        n_in, n_h, n_out = self.n_inputs, self.config.n_hidden, self.n_outputs
        n_c, window = self.config.n_critic_hidden, self.config.bptt_steps
        return {
            "W_in": (n_h, n_in), "b_in": (n_h,), "W_fb": (n_h, n_h),
            "W_out": (n_out, n_h), "b_out": (n_out,),
            "u": (n_h,), "x": (n_h,), "o": (n_out,), "action": (n_out,), "exploration": (n_out,),
            "past_inputs": (window, n_in), "past_hidden": (window + 1, n_h),
            "critic_W_in": (n_c, n_in), "critic_b_in": (n_c,),
            "critic_w_out": (n_c,), "critic_b_out": (1,),
            "elig_W_in": (n_c, n_in), "elig_b_in": (n_c,),
            "elig_w_out": (n_c,), "elig_b_out": (1,),
        }  # fmt: skip

    # ------------------------------------------------------------------ acting and learning
    def begin_episode(self, obs) -> np.ndarray:
        """Start an episode on obs0: reset the critic's eligibility and the BPTT window (and
        the hidden state if `reset_hidden_each_episode`), act on obs0. Returns the action."""
        s = self._as_observation(obs)
        self._reset_for_episode()
        value, change, self.n_past = act_and_evaluate(
            *self._kernel_arrays(), 0, self._decay, self.config.critic_value_offset, s,
            self._draw_noise())
        self._episode_begun(value, change)
        return self.action.copy()

    def observe(self, reward: float, obs, discount: float, last: bool, learn: bool = True):
        """The environment's answer to the last action: TD, learn, act on obs (unless last).

        1) TD = reward + gamma * discount * V(obs) - V(previous obs), current critic weights;
        2) if learn: actor W += eta * TD * d(n . o)/dW (the last action's noise n), critic
           w += eta_c * TD * e_critic;
        3) if not last: act on obs (fresh noise) and return the action; else return None.
        """
        self._check_in_episode()
        s = self._as_observation(obs)
        cfg = self.config
        noise = self._no_noise if last else self._draw_noise()
        td, value_next, new_value, change, self.n_past = observe_step(
            *self._kernel_arrays(), self.n_past, self._decay, cfg.critic_value_offset,
            cfg.actor_eta, cfg.critic_eta, cfg.gamma, cfg.train_feedback,
            self.value, float(reward), s, float(discount), bool(last), bool(learn), noise)
        if not self._observed(td, last, value_next, new_value, change):
            return None
        return self.action.copy()

    def _draw_noise(self) -> np.ndarray:
        return self._rng.normal(0.0, self.config.noise_sigma, self.n_outputs)

    def exploration_gradient(self) -> dict[str, np.ndarray]:
        """d(n . o_t)/dW of the last action (n = its noise), at the current weights,
        back-propagated through the BPTT window; keys W_in, b_in, W_fb, W_out, b_out
        (W_fb's is given even when it is not trained). Pure."""
        grads = {name: np.zeros_like(getattr(self, name)) for name in _ACTOR_WEIGHTS}
        if self.n_past == 0:
            return grads
        delta_out, deltas = backprop_deltas(self.W_fb, self.W_out, self.o, self.exploration,
                                            self.past_hidden, self.n_past)
        add_actor_gradient(1.0, delta_out, deltas, self.past_inputs, self.past_hidden,
                           grads["W_in"], grads["b_in"], grads["W_fb"], grads["W_out"],
                           grads["b_out"], True)
        return grads

    # ------------------------------------------------------------------ read-outs
    @property
    def last_action(self) -> np.ndarray:
        """Copy of the latest action clip(o_t + noise, -0.5, 0.5)."""
        return self.action.copy()

    # ------------------------------------------------------------------ saving
    STATE_LABEL = "noise agent state"

    def _shape_hint(self) -> str:
        return "(check n_hidden, n_critic_hidden, bptt_steps)"

    def state_dict(self) -> dict[str, np.ndarray]:
        """Copies of every array, cached scalar and the noise generator's state; loading it
        resumes bit-identically. The config is not included."""
        d = self._state_arrays()
        d[_RNG_KEY] = _encode_rng_state(self._rng.bit_generator.state)
        return d

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore from `state_dict()`; everything is checked first, so a bad dict raises
        UserError and leaves the agent unchanged."""
        arrays = self._checked_state(d, extra_keys=(_RNG_KEY,))
        n_past = arrays["n_past"]
        if n_past != int(n_past) or not 0 <= n_past <= self.config.bptt_steps:
            raise UserError(f"noise agent state: n_past {float(n_past)} is not in "
                            f"0..{self.config.bptt_steps}")
        rng_state = _decode_rng_state(d[_RNG_KEY])
        self._assign_state(arrays)
        self.n_past = int(n_past)
        self._rng.bit_generator.state = rng_state


# ============================================================================= generator state

_MASK64 = (1 << 64) - 1


def _encode_rng_state(state: dict) -> np.ndarray:
    """A PCG64 state as uint64[6] (an .npz stores it without pickling)."""
    inner = state["state"]
    return np.array([inner["state"] >> 64, inner["state"] & _MASK64,
                     inner["inc"] >> 64, inner["inc"] & _MASK64,
                     state["has_uint32"], state["uinteger"]], dtype=np.uint64)


def _decode_rng_state(encoded) -> dict:
    try:
        a = np.asarray(encoded)
        if a.shape != (6,) or a.dtype != np.uint64:
            raise ValueError(f"shape {a.shape}, dtype {a.dtype}")
        v = [int(x) for x in a]
    except (TypeError, ValueError) as exc:
        raise UserError(f"noise agent state: {_RNG_KEY} must be 6 uint64 values ({exc})") from None
    return {"bit_generator": "PCG64",
            "state": {"state": (v[0] << 64) | v[1], "inc": (v[2] << 64) | v[3]},
            "has_uint32": v[4], "uinteger": v[5]}
