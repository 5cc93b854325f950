"""Plain-numpy reference of the noise-driven baseline (Shibata & Goto, RLDM 2017, Fig. 4(a):
the conventional learner): its equations, written for clarity. `chaos_mj.learners.noise.
kernels` is the fast path, tested step for step against `NoiseReference`
(tests/test_reference.py) on the same noise draws.

Equations (one control step t; shared parts, f and the critic, in `chaos_mj.learners.reference`)
------------------------------------------------------------------------------------------------

Actor, acting on s_t: the recurrent actor with tau = 1 (W_fb small: not chaotic), and noise::

    u_t = W_in s_t + b_in + W_fb x_{t-1},   x_t = f(u_t),   o_t = f(W_out x_t + b_out)
    n_t ~ N(0, sigma^2) per output            (drawn from the learner's generator, only when
                                               it acts: not on an episode's last step)
    a_t = clip(o_t + n_t, low, high)

BPTT window, K = bptt_steps (zero at every episode start; k_t = min(k_{t-1} + 1, K) steps of
the episode in it, k = 0 at the start)::

    past_inputs[k] = s_{t-k}   (k < K),        past_hidden[k] = x_{t-k}   (k <= K)

Learning, when TD_t arrives: the actor climbs J_t = n_t . o_t (the noise is the error of the
output, as in the paper), back-propagated through k_t steps, at the current weights::

    delta_out = n_t * f'(o_t)
    delta_0   = f'(x_t) * (W_out^T delta_out)
    delta_k   = f'(x_{t-k}) * (W_fb^T delta_{k-1})                  k = 1 .. k_t - 1
    dJ/dW_out = delta_out x_t^T                     dJ/db_out = delta_out
    dJ/dW_in  = sum_k delta_k s_{t-k}^T             dJ/db_in  = sum_k delta_k
    dJ/dW_fb  = sum_k delta_k x_{t-k-1}^T           (used only if train_feedback)
    W += eta_a TD_t dJ/dW   for every trained W

The critic's output bias learns at the full eta_c (kappa_c = 1). The reported output change
is mean_k |o_t,k - o_{t-1},k| (noise excluded).

Symbols (beyond those of `chaos_mj.learners.reference`)
-------------------------------------------------------

    symbol      code name                       shape          meaning
    n_t         exploration                     (n_out,)       the noise of the latest action
    a_t         action                          (n_out,)       the latest action
    sigma       config noise_sigma                             noise standard deviation
    K           config bptt_steps                              BPTT window
    k_t         n_past                                         steps of the episode in it
                past_inputs                     (K, n_in)      s_t, s_{t-1}, ...
                past_hidden                     (K + 1, n_h)   x_t, x_{t-1}, ...
    eta_a       config actor_eta                               actor's learning rate
    low, high   action_low, action_high         (n_out,)       action bounds
                noise_rng_state                 (6,) uint64    the noise generator's state
"""

from __future__ import annotations

import numpy as np

from chaos_mj.learners.noise.learner import RNG_KEY, decode_rng_state, encode_rng_state
from chaos_mj.learners.reference import ReferenceLearner, f_prime, forward


def exploration_gradient(p, n_past):
    """dJ/dW of J = exploration . o_t through n_past steps: dict keyed by weight name."""
    delta_out = p["exploration"] * f_prime(p["o"])
    hidden, inputs = p["past_hidden"], p["past_inputs"]
    deltas = [f_prime(hidden[0]) * (p["W_out"].T @ delta_out)]
    for k in range(1, n_past):
        deltas.append(f_prime(hidden[k]) * (p["W_fb"].T @ deltas[-1]))
    return {"W_out": np.outer(delta_out, hidden[0]), "b_out": delta_out,
            "W_in": sum(np.outer(d, inputs[k]) for k, d in enumerate(deltas)),
            "b_in": sum(deltas),
            "W_fb": sum(np.outer(d, hidden[k + 1]) for k, d in enumerate(deltas))}


class NoiseReference(ReferenceLearner):
    """The noise-driven learner in numpy: begin_episode, observe, state_dict as
    `NoiseActorCritic`'s, from one of its state dicts (and its action bounds). It draws its
    noise from a generator restored from the state dict's noise_rng_state, exactly as the
    learner draws it, so both see the same n_t."""

    EPISODE_BUFFERS = ("past_inputs", "past_hidden")
    SCALARS = ReferenceLearner.SCALARS + ("n_past",)

    def __init__(self, config, state: dict, action_bounds=(-0.5, 0.5)):
        super().__init__(config, {k: v for k, v in state.items() if k != RNG_KEY})
        self.n_past = int(self.n_past)
        self.rng = np.random.Generator(np.random.PCG64())
        self.rng.bit_generator.state = decode_rng_state(state[RNG_KEY])
        self.low, self.high = (np.asarray(b, dtype=np.float64) for b in action_bounds)

    def begin_episode(self, s):
        self.n_past = 0
        return super().begin_episode(s)

    def _act(self, s) -> float:
        p = self.p
        noise = self.rng.normal(0.0, self.config.noise_sigma, p["o"].shape[0])
        u, x, o = forward(p, 1.0, s, p["u"], p["x"])
        p["past_inputs"] = np.vstack([s, p["past_inputs"][:-1]])
        p["past_hidden"] = np.vstack([x, p["x"], p["past_hidden"][1:-1]])
        self.n_past = min(self.n_past + 1, self.config.bptt_steps)
        change = float(np.mean(np.abs(o - p["o"])))
        p["u"], p["x"], p["o"] = u, x, o
        p["action"] = np.clip(o + noise, self.low, self.high)
        p["exploration"] = noise
        return change

    def _learn_actor(self, td) -> None:
        trained = ("W_in", "b_in", "W_out", "b_out") + (
            ("W_fb",) if self.config.train_feedback else ())
        grads = exploration_gradient(self.p, self.n_past)
        for name in trained:
            self.p[name] = self.p[name] + self.config.actor_eta * td * grads[name]

    def action(self):
        return self.p["action"].copy()

    def state_dict(self) -> dict[str, np.ndarray]:
        d = super().state_dict()
        d[RNG_KEY] = encode_rng_state(self.rng.bit_generator.state)
        return d
