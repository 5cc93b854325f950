"""Numba kernels both learners share: array primitives, the recurrent actor's forward pass
and the layered TD(lambda) critic. Their plain-numpy specification is
`chaos_mj.learners.reference` (equations and symbols there); the tests check them step for
step against it.

Rules of every kernel here and in the learners' own `kernels` modules:

* module-level ``@njit(cache=True)`` functions: compiled once per machine, cached on disk;
* ``fastmath`` off and every sum in a fixed order (written out below), so a run is bit-for-bit
  reproducible and agrees with the numpy reference to rounding;
* weight, trace and eligibility matrices are column-major (Fortran order) so that inner loops
  run over contiguous memory; kernels index them as W[j, i] (to j, from i) whatever the
  layout, so a C-ordered array gives the same numbers, only slower;
* arrays travel in named tuples whose field names are the learner's state-dict keys (and so,
  with the prefix "agent.", its checkpoint keys): `Critic` here, the actors' tuples in
  `chaotic.kernels` and `noise.kernels`. A kernel reads ``critic.elig_W_in``, never a
  positional array, so no call can swap two arrays. Kernels are generic over the tuple type:
  `actor_forward` takes any tuple with fields W_in, b_in, W_fb, W_out, b_out;
* kernels that take named tuples are ``inline="always"``: numba compiles them into their
  caller, with no call boundary (passing a tuple of a dozen arrays to a compiled call costs
  about 1 us a step in reference counting); numba types a named tuple's fields by name on
  every call from Python (about 0.8 us a tuple), so the learners call their per-step kernels
  through ``*_flat`` entry points taking ``tuple(named_tuple)``, rebuilt inside in field order.

Numba caches a kernel with the code of the kernels it calls compiled in, but re-checks only
its own file: after editing this file, delete the ``__pycache__/*.nbi`` / ``*.nbc`` files of
``chaotic/`` and ``noise/`` too.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

Critic = namedtuple("Critic", ["critic_W_in", "critic_b_in", "critic_w_out", "critic_b_out",
                               "elig_W_in", "elig_b_in", "elig_w_out", "elig_b_out"])
"""The layered critic's weights and their TD(lambda) eligibilities (state-dict keys)."""

ActorWeights = namedtuple("ActorWeights", ["W_in", "b_in", "W_fb", "W_out", "b_out"])
"""The recurrent actor's weights alone (e.g. to hold a gradient of the same shapes)."""

HiddenState = namedtuple("HiddenState", ["u", "x", "o"])
"""Internal state u, hidden outputs x = f(u), network outputs o of one step."""


@njit(cache=True)
def squash(u):
    """f(u) = 1 / (1 + exp(-u)) - 0.5, in (-0.5, 0.5); saturates cleanly (no NaN) for huge |u|."""
    return 1.0 / (1.0 + math.exp(-u)) - 0.5


@njit(cache=True)
def dot(a, b):
    """sum_i a[i] * b[i], summed left to right."""
    total = 0.0
    for i in range(a.shape[0]):
        total += a[i] * b[i]
    return total


@njit(cache=True)
def matvec(W, v, out):
    """out = W v, accumulated column by column: out = sum_i v_i W[:, i], i ascending.

    Each column of a column-major W is contiguous, so the inner loop vectorises without
    reordering any sum. Columns with v_i == 0 are skipped: the visual observations are mostly
    zeros, and adding 0 * w (finite w) changes nothing.
    """
    out[:] = 0.0
    for i in range(W.shape[1]):
        vi = v[i]
        if vi != 0.0:
            for j in range(out.shape[0]):
                out[j] += vi * W[j, i]


@njit(cache=True)
def add_scaled_matrix(W, C, rate):
    """W += rate * C, elementwise, column by column (W and C column-major)."""
    for i in range(W.shape[1]):
        for j in range(W.shape[0]):
            W[j, i] += rate * C[j, i]


@njit(cache=True)
def add_scaled_vector(w, c, rate):
    """w += rate * c, elementwise."""
    for i in range(w.shape[0]):
        w[i] += rate * c[i]


@njit(cache=True)
def hidden_outputs(u):
    """x = f(u), elementwise (a new array)."""
    x = np.empty_like(u)
    for j in range(u.shape[0]):
        x[j] = squash(u[j])
    return x


@njit(cache=True)
def mean_abs_change(new, old):
    """mean_k |new_k - old_k|, summed left to right."""
    total = 0.0
    for k in range(new.shape[0]):
        total += abs(new[k] - old[k])
    return total / new.shape[0]


# ----------------------------------------------------------------------------- actor


@njit(cache=True, inline="always")
def actor_output(weights, x, o):
    """o = f(W_out x + b_out), written into o."""
    matvec(weights.W_out, x, o)
    for k in range(o.shape[0]):
        o[k] = squash(o[k] + weights.b_out[k])


@njit(cache=True, inline="always")
def actor_forward(weights, leak, s, prev, new):
    """One step of the recurrent actor from `prev` (fields u, x) on input s, into `new`
    (fields u, x, o); nothing else changes.

        u_t = (1 - leak) u_{t-1} + leak (W_in s_t + b_in + W_fb x_{t-1}),   leak = 1/tau
        x_t = f(u_t),   o_t = f(W_out x_t + b_out)

    With leak = 1 (tau = 1) this is exactly the paper's x_t = f(W_in s_t + b + W_fb x_{t-1}).
    prev.x must be f(prev.u) (the learners keep both; `actor_dynamics` derives it).
    """
    n_hidden = prev.u.shape[0]
    from_inputs = np.empty(n_hidden)
    from_feedback = np.empty(n_hidden)
    matvec(weights.W_in, s, from_inputs)
    matvec(weights.W_fb, prev.x, from_feedback)
    for j in range(n_hidden):
        drive = from_inputs[j] + weights.b_in[j] + from_feedback[j]
        new.u[j] = (1.0 - leak) * prev.u[j] + leak * drive
        new.x[j] = squash(new.u[j])
    actor_output(weights, new.x, new.o)


@njit(cache=True, inline="always")
def empty_step(weights):
    """A HiddenState of fresh arrays shaped for the actor `weights`."""
    n_hidden, n_outputs = weights.W_fb.shape[0], weights.b_out.shape[0]
    return HiddenState(np.empty(n_hidden), np.empty(n_hidden), np.empty(n_outputs))


@njit(cache=True)
def actor_dynamics(weights, leak, s, u_prev):
    """The actor as a pure map of its internal state: u_{t-1} -> (u_t, o_t), with
    x_{t-1} = f(u_{t-1}). Allocates its results, changes nothing (Lyapunov measurements)."""
    new = empty_step(weights)
    prev = HiddenState(u_prev, hidden_outputs(u_prev), new.o)  # prev.o is not read
    actor_forward(weights, leak, s, prev, new)
    return new.u, new.o


@njit(cache=True)
def output_of_state(weights, u):
    """The network output of internal state u: o = f(W_out f(u) + b_out) (a new array)."""
    o = np.empty(weights.b_out.shape[0])
    actor_output(weights, hidden_outputs(u), o)
    return o


@njit(cache=True, inline="always")
def keep_state(state, new):
    """state.u, state.x, state.o <- new's (in place)."""
    state.u[:] = new.u
    state.x[:] = new.x
    state.o[:] = new.o


# ----------------------------------------------------------------------------- critic


@njit(cache=True, inline="always")
def critic_value(critic, offset, s, h):
    """V(s) of the layered critic; writes its hidden outputs into h.

        h_j = f(critic_W_in[j] . s + critic_b_in[j])
        V(s) = critic_w_out . h + critic_b_out + offset
    """
    matvec(critic.critic_W_in, s, h)
    for j in range(h.shape[0]):
        h[j] = squash(h[j] + critic.critic_b_in[j])
    return dot(critic.critic_w_out, h) + critic.critic_b_out[0] + offset


@njit(cache=True, inline="always")
def accumulate_critic_gradient(critic, decay, h, s):
    """Eligibility e <- decay * e + dV(s)/dw, decay = gamma * lambda, h = hidden outputs at s.

        dV/dcritic_w_out[j]  = h_j                    dV/dcritic_b_out = 1
        dV/dcritic_W_in[j,i] = w_out[j] f'_j s_i      dV/dcritic_b_in[j] = w_out[j] f'_j
        f'_j = (0.5 + h_j) (0.5 - h_j)                (the logistic's sigma (1 - sigma))
    """
    n_hidden = h.shape[0]
    back = np.empty(n_hidden)
    for j in range(n_hidden):
        back[j] = critic.critic_w_out[j] * (0.5 + h[j]) * (0.5 - h[j])
    e_W_in = critic.elig_W_in
    for i in range(e_W_in.shape[1]):  # column by column: elig_W_in is column-major
        s_i = s[i]
        for j in range(n_hidden):
            e_W_in[j, i] = decay * e_W_in[j, i] + back[j] * s_i
    for j in range(n_hidden):
        critic.elig_b_in[j] = decay * critic.elig_b_in[j] + back[j]
        critic.elig_w_out[j] = decay * critic.elig_w_out[j] + h[j]
    critic.elig_b_out[0] = decay * critic.elig_b_out[0] + 1.0


@njit(cache=True, inline="always")
def critic_evaluate(critic, decay, offset, s):
    """V(s), after e <- decay * e + dV(s)/dw (the critic's part of acting on s)."""
    h = np.empty(critic.critic_b_in.shape[0])
    value = critic_value(critic, offset, s, h)
    accumulate_critic_gradient(critic, decay, h, s)
    return value


@njit(cache=True, inline="always")
def td_error(critic, offset, gamma, value, reward, s_next, discount):
    """(TD_t, V(s_{t+1})): TD_t = r_{t+1} + gamma * discount * V(s_{t+1}) - V(s_t), with the
    current critic weights; `value` is the cached V(s_t)."""
    h = np.empty(critic.critic_b_in.shape[0])
    value_next = critic_value(critic, offset, s_next, h)
    return reward + gamma * discount * value_next - value, value_next


@njit(cache=True, inline="always")
def critic_learn(critic, rate, bias_rate):
    """Critic update along its eligibility:  w += rate * e,  rate = eta_critic * TD_t, except
    the output bias:  critic_b_out += bias_rate * elig_b_out."""
    add_scaled_matrix(critic.critic_W_in, critic.elig_W_in, rate)
    add_scaled_vector(critic.critic_b_in, critic.elig_b_in, rate)
    add_scaled_vector(critic.critic_w_out, critic.elig_w_out, rate)
    add_scaled_vector(critic.critic_b_out, critic.elig_b_out, bias_rate)
