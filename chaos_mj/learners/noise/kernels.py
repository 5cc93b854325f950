"""Numba kernels of the noise-driven baseline: one call per step.

The specification is `chaos_mj.learners.noise.reference` (equations, symbols); these are its
fast path, tested step for step against it. Rules as in `chaos_mj.learners.shared_kernels`
(fixed summation order, no fastmath, column-major weights; the BPTT window row-major, its
rows are copied whole), whose forward pass and critic kernels are used here.

Arguments: `NoiseActor` (the actor's arrays, named as in the state dict), the shared `Critic`
and `NoiseParams` (the constants of a run). `n_past` is the number of steps of the episode in
the BPTT window (at most bptt_steps); the kernels return its new value.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from chaos_mj.learners import shared_kernels as shared

NoiseActor = namedtuple("NoiseActor", [
    "W_in", "b_in", "W_fb", "W_out", "b_out",  # weights (W_fb trained only if train_feedback)
    "u", "x", "o",                             # internal state, hidden outputs, outputs
    "action", "exploration",                   # a_t = clip(o_t + n_t), and the noise n_t
    "past_inputs", "past_hidden",              # BPTT window: s_{t-k} (k < K), x_{t-k} (k <= K)
])  # fmt: skip
"""The noise-driven actor's arrays, named as in the state dict."""

NoiseParams = namedtuple("NoiseParams", [
    "decay", "critic_value_offset", "actor_eta", "critic_eta", "gamma", "train_feedback",
    "action_low", "action_high",
])  # fmt: skip
"""Constants of a run: decay = gamma * critic_lambda, the action bounds (arrays, one entry
per output), the rest config fields."""


@njit(cache=True, inline="always")
def actor_act(actor, params, n_past, s, noise):
    """Advance the actor one step on s, in place (tau = 1, no leak); act with noise; record
    the BPTT window.

        u, x, o <- forward(s, x_{t-1});   action = clip(o + noise, low, high);
        exploration = noise;   past_inputs[k] = s_{t-k} (k < K),  past_hidden[k] = x_{t-k} (k <= K)

    Returns (mean_k |o_t - o_{t-1}|, steps now in the window = min(n_past + 1, K)).
    """
    new = shared.empty_step(actor)
    shared.actor_forward(actor, 1.0, s, actor, new)
    past_inputs, past_hidden = actor.past_inputs, actor.past_hidden
    window = past_inputs.shape[0]
    for k in range(window - 1, 0, -1):
        past_inputs[k, :] = past_inputs[k - 1, :]
    for k in range(window, 1, -1):
        past_hidden[k, :] = past_hidden[k - 1, :]
    past_inputs[0, :] = s
    past_hidden[1, :] = actor.x
    past_hidden[0, :] = new.x
    change = shared.mean_abs_change(new.o, actor.o)
    for k in range(new.o.shape[0]):
        actor.action[k] = min(max(new.o[k] + noise[k], params.action_low[k]),
                              params.action_high[k])
        actor.exploration[k] = noise[k]
    shared.keep_state(actor, new)
    return change, min(n_past + 1, window)


@njit(cache=True, inline="always")
def backprop_deltas(actor, n_past):
    """Back-propagated errors of J = exploration . o_t (current weights).

        delta_out_k    = n_k f'(o_k)                         (f'(y) = (0.5 + y)(0.5 - y))
        deltas[0, j]   = f'(x_t,j) sum_k W_out[k, j] delta_out_k
        deltas[k+1, j] = f'(x_{t-k-1},j) sum_i W_fb[i, j] deltas[k, i]     (k + 1 < n_past)

    deltas[k] is dJ/du_{t-k}. Returns (delta_out, deltas).
    """
    W_fb, W_out, o, past_hidden = actor.W_fb, actor.W_out, actor.o, actor.past_hidden
    n_out, n_hidden = W_out.shape
    delta_out = np.empty(n_out)
    for k in range(n_out):
        delta_out[k] = actor.exploration[k] * (0.5 + o[k]) * (0.5 - o[k])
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


@njit(cache=True, inline="always")
def add_actor_gradient(weights, window, scale, delta_out, deltas, with_feedback):
    """weights += scale * dJ/dW for every trained connection (W_fb only if with_feedback);
    `weights` has fields W_in, b_in, W_fb, W_out, b_out (the actor, or an ActorWeights of
    zeros to read the gradient), `window` the fields past_inputs, past_hidden:

        dJ/dW_out[k, j] = delta_out_k x_t,j            dJ/db_out[k] = delta_out_k
        dJ/dW_in[j, i]  = sum_k deltas[k, j] s_{t-k},i  dJ/db_in[j]  = sum_k deltas[k, j]
        dJ/dW_fb[j, i]  = sum_k deltas[k, j] x_{t-k-1},i
    """
    W_in, W_fb, W_out = weights.W_in, weights.W_fb, weights.W_out
    past_inputs, past_hidden = window.past_inputs, window.past_hidden
    n_out, n_hidden = W_out.shape
    for j in range(n_hidden):
        x_j = past_hidden[0, j]
        for k in range(n_out):
            W_out[k, j] += scale * delta_out[k] * x_j
    for k in range(n_out):
        weights.b_out[k] += scale * delta_out[k]
    for step in range(deltas.shape[0]):
        for i in range(W_in.shape[1]):
            s_i = past_inputs[step, i]
            if s_i != 0.0:  # sensors are mostly zeros
                for j in range(n_hidden):
                    W_in[j, i] += scale * deltas[step, j] * s_i
        for j in range(n_hidden):
            weights.b_in[j] += scale * deltas[step, j]
        if with_feedback:
            for i in range(n_hidden):
                x_i = past_hidden[step + 1, i]
                for j in range(n_hidden):
                    W_fb[j, i] += scale * deltas[step, j] * x_i


@njit(cache=True, inline="always")
def actor_learn(actor, n_past, rate, with_feedback):
    """Actor update: W += rate * d(n . o_t)/dW, rate = actor_eta * TD_t."""
    delta_out, deltas = backprop_deltas(actor, n_past)
    add_actor_gradient(actor, actor, rate, delta_out, deltas, with_feedback)


@njit(cache=True, inline="always")
def act_and_evaluate(actor, critic, params, n_past, s, noise):
    """Act on s, then V(s) and e <- decay * e + dV(s)/dw. Returns (V(s), mean |do|, n_past)."""
    change, n_past = actor_act(actor, params, n_past, s, noise)
    value = shared.critic_evaluate(critic, params.decay, params.critic_value_offset, s)
    return value, change, n_past


@njit(cache=True, inline="always")
def observe_step(actor, critic, params, n_past, value, reward, s_next, discount, last, learn,
                 noise):
    """TD, learn (actor along the last action's noise gradient, critic along e), act on s_next
    with `noise` (unused on the last step).

    Returns (TD_t, V(s_next) before the update, after it, mean |do|, n_past), like
    `chaos_mj.learners.chaotic.kernels.observe_step`. The critic's output bias learns at the
    full critic_eta.
    """
    td, value_next = shared.td_error(critic, params.critic_value_offset, params.gamma, value,
                                     reward, s_next, discount)
    if learn:
        actor_learn(actor, n_past, params.actor_eta * td, params.train_feedback)
        shared.critic_learn(critic, params.critic_eta * td, params.critic_eta * td)
    if last:
        return td, value_next, value_next, 0.0, n_past
    new_value, change, n_past = act_and_evaluate(actor, critic, params, n_past, s_next, noise)
    return td, value_next, new_value, change, n_past


# ----------------------------------------------------------------------------- entry points
# From Python, plain tuples (faster to dispatch than the named ones, see shared_kernels):
# the named tuples are rebuilt here, in their own field order.


@njit(cache=True)
def act_and_evaluate_flat(actor, critic, params, n_past, s, noise):
    """`act_and_evaluate` on tuple(NoiseActor), tuple(Critic), tuple(NoiseParams)."""
    return act_and_evaluate(NoiseActor(*actor), shared.Critic(*critic), NoiseParams(*params),
                            n_past, s, noise)


@njit(cache=True)
def observe_step_flat(actor, critic, params, n_past, value, reward, s_next, discount, last,
                      learn, noise):
    """`observe_step` on tuple(NoiseActor), tuple(Critic), tuple(NoiseParams)."""
    return observe_step(NoiseActor(*actor), shared.Critic(*critic), NoiseParams(*params),
                        n_past, value, reward, s_next, discount, last, learn, noise)
