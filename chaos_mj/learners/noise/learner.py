"""The conventional baseline: a NON-chaotic recurrent actor explored by external noise.

Shibata & Goto (RLDM 2017), Fig. 4(a), "our conventional works": a random number rnd_k is
added to each actor output, and the actor is trained by back-propagation (through time) with
rnd_k * TD as the error of output k. The equations are `chaos_mj.learners.noise.reference`
(plain numpy, the specification), in short:

    hidden  u_t = W_in s_t + b_in + W_fb x_{t-1},   x_t = f(u_t)   (no leak; W_fb small, so
            the hidden dynamics contract: Lyapunov exponent < 0)
    output  o_t = f(W_out x_t + b_out)               in (-0.5, 0.5)
    action  a_t = clip(o_t + n_t, low, high),   n_t ~ N(0, noise_sigma) per output
    actor   W += actor_eta * TD_t * d(n_t . o_t)/dW
    critic  exactly the chaotic learner's layered TD(lambda) critic (shared kernels).

The action bounds [low, high] are a constructor argument (the task's action spec; default
[-0.5, 0.5]). d(n . o_t)/dW is back-propagated from the outputs through x_t and, for
bptt_steps > 1, through the recurrent layer into the bptt_steps - 1 earlier steps of the
episode (truncated BPTT; the hidden state before the window is a constant). bptt_steps = 1 is
the one-step gradient: x_{t-1} is treated as a constant. The gradient is taken at the weights
that produced a_t, which are the current ones when TD_t arrives (the actor learns only then).

Randomness: the initial weights are drawn like `ChaoticActorCritic`'s, from
``np.random.default_rng(seed)`` in the same order (so a seed gives the same critic and the
same weight pattern, only W_fb scaled down); the noise comes from the learner's own
generator, seeded from ``SeedSequence(seed).spawn(1)``, whose state is part of `state_dict()`:
a resumed run continues bit-identically.

Public API: the same as `ChaoticActorCritic`, plus `action` (the last action, noise
included), `exploration` (its noise n_t) and `exploration_gradient()` (d(n . o)/dW of the
last action, for checks).

The error is the random number itself, as in the paper, not the clipped a_t - o_t: near a
saturated output the clipped deviation has a non-zero mean, and times a biased TD error it
drives the outputs into saturation (seen here: the robot ends up driving backwards).
"""

from __future__ import annotations

import numpy as np

from chaos_mj.errors import UserError
from chaos_mj.learners.noise import kernels
from chaos_mj.learners.noise.config import PRESETS, NoiseConfig, field_docs, preset
from chaos_mj.learners.noise.kernels import NoiseActor, NoiseParams
from chaos_mj.learners.recurrent import RecurrentActorCritic
from chaos_mj.learners.shared_kernels import ActorWeights

# Kept importable from here (the config lived in this module before).
__all__ = ["PRESETS", "NoiseActorCritic", "NoiseConfig", "field_docs", "preset"]

RNG_KEY = "noise_rng_state"
"""State-dict key of the noise generator's state: PCG64 as uint64[6] (state hi/lo, inc hi/lo,
has_uint32, uinteger)."""


class NoiseActorCritic(RecurrentActorCritic):
    """Actor: n_inputs -> n_hidden recurrent (non-chaotic) units -> n_outputs, plus Gaussian
    noise on the outputs; critic: the chaotic learner's layered TD(lambda) net.

    Read-outs as `ChaoticActorCritic`: `last_td`, `last_value`, `last_output_change` (mean
    |o_t - o_{t-1}| of the network outputs, noise excluded), `hidden`, `hidden_outputs`,
    `outputs` (o_t, noise excluded), `in_episode`; and `action` (o_t + noise, clipped to the
    bounds: what the robot got).
    """

    ACTOR = NoiseActor
    SCALARS = ("value", "last_td", "last_value", "last_output_change", "in_episode", "n_past")
    EPISODE_BUFFERS = ("elig_W_in", "elig_b_in", "elig_w_out", "elig_b_out",
                       "past_inputs", "past_hidden")
    ROW_MAJOR = ("past_inputs", "past_hidden")  # the window's rows are copied whole
    FINITE_BOUNDS = False  # clipping to an infinite bound is no clipping
    STATE_LABEL = "noise agent state"

    def __init__(self, config: NoiseConfig, n_inputs: int, n_outputs: int, seed: int,
                 action_bounds=None):
        """`action_bounds`: (low, high), numbers or one per output; default (-0.5, 0.5)."""
        super().__init__(config, n_inputs, n_outputs, seed, action_bounds)
        self._leak = 1.0  # no leak: the paper's conventional actor
        self._params = NoiseParams(
            decay=config.gamma * config.critic_lambda,
            critic_value_offset=config.critic_value_offset, actor_eta=config.actor_eta,
            critic_eta=config.critic_eta, gamma=config.gamma,
            train_feedback=config.train_feedback,
            action_low=self.action_low, action_high=self.action_high)
        self._rng = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(1)[0])
        self._no_noise = np.zeros(self.n_outputs)
        self.n_past = 0

    def _extra_shapes(self) -> dict[str, tuple[int, ...]]:
        n_in, n_h, n_out = self.n_inputs, self.config.n_hidden, self.n_outputs
        window = self.config.bptt_steps
        return {"action": (n_out,), "exploration": (n_out,),
                "past_inputs": (window, n_in), "past_hidden": (window + 1, n_h)}

    # ------------------------------------------------------------------ acting and learning
    def begin_episode(self, obs) -> np.ndarray:
        """Start an episode on obs0: reset the critic's eligibility and the BPTT window (and
        the hidden state if `reset_hidden_each_episode`), act on obs0. Returns the action."""
        s = self._as_observation(obs)
        self._reset_for_episode()
        value, change, self.n_past = kernels.act_and_evaluate_flat(
            *self._flat(), 0, s, self._draw_noise())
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
        noise = self._no_noise if last else self._draw_noise()
        td, value_next, new_value, change, self.n_past = kernels.observe_step_flat(
            *self._flat(), self.n_past, self.value, float(reward), s, float(discount),
            bool(last), bool(learn), noise)
        if not self._observed(td, last, value_next, new_value, change):
            return None
        return self.action.copy()

    def _draw_noise(self) -> np.ndarray:
        return self._rng.normal(0.0, self.config.noise_sigma, self.n_outputs)

    def _emit(self, o: np.ndarray) -> np.ndarray:
        """The noise-free action of outputs o: o clipped to the action bounds."""
        return np.minimum(np.maximum(o, self.action_low), self.action_high)

    def exploration_gradient(self) -> dict[str, np.ndarray]:
        """d(n . o_t)/dW of the last action (n = its noise), at the current weights,
        back-propagated through the BPTT window; keys W_in, b_in, W_fb, W_out, b_out
        (W_fb's is given even when it is not trained). Pure."""
        grads = ActorWeights(*(np.zeros_like(getattr(self, name))
                               for name in ActorWeights._fields))
        if self.n_past > 0:
            delta_out, deltas = kernels.backprop_deltas(self.actor, self.n_past)
            kernels.add_actor_gradient(grads, self.actor, 1.0, delta_out, deltas, True)
        return grads._asdict()

    # ------------------------------------------------------------------ read-outs
    @property
    def last_action(self) -> np.ndarray:
        """Copy of the latest action clip(o_t + noise, low, high)."""
        return self.action.copy()

    # ------------------------------------------------------------------ saving
    def _shape_hint(self) -> str:
        return "(check n_hidden, n_critic_hidden, bptt_steps)"

    def state_dict(self) -> dict[str, np.ndarray]:
        """Copies of every array, cached scalar and the noise generator's state; loading it
        resumes bit-identically. The config is not included."""
        d = self._state_arrays()
        d[RNG_KEY] = encode_rng_state(self._rng.bit_generator.state)
        return d

    def load_state_dict(self, d: dict[str, np.ndarray]) -> None:
        """Restore from `state_dict()`; everything is checked first, so a bad dict raises
        UserError and leaves the agent unchanged."""
        arrays = self._checked_state(d, extra_keys=(RNG_KEY,))
        n_past = arrays["n_past"]
        if n_past != int(n_past) or not 0 <= n_past <= self.config.bptt_steps:
            raise UserError(f"noise agent state: n_past {float(n_past)} is not in "
                            f"0..{self.config.bptt_steps}")
        rng_state = decode_rng_state(d[RNG_KEY])
        self._assign_state(arrays)
        self.n_past = int(n_past)
        self._rng.bit_generator.state = rng_state


# ============================================================================= generator state

_MASK64 = (1 << 64) - 1


def encode_rng_state(state: dict) -> np.ndarray:
    """A PCG64 state as uint64[6] (an .npz stores it without pickling)."""
    inner = state["state"]
    return np.array([inner["state"] >> 64, inner["state"] & _MASK64,
                     inner["inc"] >> 64, inner["inc"] & _MASK64,
                     state["has_uint32"], state["uinteger"]], dtype=np.uint64)


def decode_rng_state(encoded) -> dict:
    """The PCG64 state dict of `encode_rng_state`'s array; UserError if it is not one."""
    try:
        a = np.asarray(encoded)
        if a.shape != (6,) or a.dtype != np.uint64:
            raise ValueError(f"shape {a.shape}, dtype {a.dtype}")
        v = [int(x) for x in a]
    except (TypeError, ValueError) as exc:
        raise UserError(f"noise agent state: {RNG_KEY} must be 6 uint64 values ({exc})") from None
    return {"bit_generator": "PCG64",
            "state": {"state": (v[0] << 64) | v[1], "inc": (v[2] << 64) | v[3]},
            "has_uint32": v[4], "uinteger": v[5]}
