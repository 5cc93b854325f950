"""Numba kernels of the learner's hot loop (pure array code, no Python objects).

All kernels are module-level ``@njit(cache=True)`` functions, so they compile once per
machine (cached on disk), not once per agent. ``fastmath`` is off: every sum is evaluated in
a fixed order, so a run is bit-for-bit reproducible and agrees with a plain numpy
transcription of the equations to rounding. Weight, trace and eligibility matrices are
column-major (Fortran order) so that every inner loop runs over contiguous memory; the
kernels index them as W[j, i] (to j, from i) whatever their layout, so a C-ordered array
gives the same numbers, only slower (and one more compilation).

Notation (one step t):
    f(u) = 1 / (1 + exp(-u)) - 0.5                 outputs in (-0.5, 0.5)
    actor  u_t = (1 - 1/tau) u_{t-1} + (1/tau) (W_in s_t + b_in + W_fb x_{t-1}),  x_t = f(u_t)
           o_t = f(W_out x_t + b_out)               the action
    traces C[j,i] <- (1 - |dy_j|) C[j,i] + dy_j * in_i    (dy = y_t - y_{t-1}; bias: in_i = 1)
    critic h = f(Wc_in s + bc_in),  V(s) = wc_out . h + bc_out + offset
    TD_t = r_{t+1} + gamma * discount * V(s_{t+1}) - V(s_t)
    actor  W += eta_actor * TD_t * C_t              critic  w += eta_critic * TD_t * e_t
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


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

    Weight matrices are stored column-major (Fortran order), so each column is contiguous
    and the inner loop vectorises without reordering any sum. Columns with v_i == 0 are
    skipped: the visual observations are mostly zeros, and adding 0 * w (finite w) changes
    nothing.
    """
    out[:] = 0.0
    for i in range(W.shape[1]):
        vi = v[i]
        if vi != 0.0:
            for j in range(out.shape[0]):
                out[j] += vi * W[j, i]


# ----------------------------------------------------------------------------- actor


@njit(cache=True)
def actor_forward(W_in, b_in, W_fb, W_out, b_out, leak, s, u_prev, x_prev, u_new, x_new, o_new):
    """One step of the chaotic actor; writes u_new, x_new, o_new (inputs are not changed).

        u_t = (1 - leak) u_{t-1} + leak (W_in s_t + b_in + W_fb x_{t-1}),   leak = 1/tau
        x_t = f(u_t),   o_t = f(W_out x_t + b_out)

    With leak = 1 (tau = 1) this is exactly the paper's x_t = f(W_in s_t + b + W_fb x_{t-1}).
    x_prev must be f(u_prev) (the agent keeps both; `actor_dynamics` derives it).
    """
    n_hidden = u_prev.shape[0]
    from_inputs = np.empty(n_hidden)
    from_feedback = np.empty(n_hidden)
    matvec(W_in, s, from_inputs)
    matvec(W_fb, x_prev, from_feedback)
    for j in range(n_hidden):
        drive = from_inputs[j] + b_in[j] + from_feedback[j]
        u_new[j] = (1.0 - leak) * u_prev[j] + leak * drive
        x_new[j] = squash(u_new[j])
    matvec(W_out, x_new, o_new)
    for k in range(o_new.shape[0]):
        o_new[k] = squash(o_new[k] + b_out[k])


@njit(cache=True)
def hidden_outputs(u):
    """x = f(u), elementwise."""
    x = np.empty_like(u)
    for j in range(u.shape[0]):
        x[j] = squash(u[j])
    return x


@njit(cache=True)
def actor_dynamics(W_in, b_in, W_fb, W_out, b_out, leak, s, u_prev):
    """The actor as a pure map of its internal state: u_{t-1} -> (u_t, o_t), x_{t-1} = f(u_{t-1}).

    Allocates its results and changes nothing else (for Lyapunov measurements).
    """
    u_new = np.empty_like(u_prev)
    x_new = np.empty_like(u_prev)
    o_new = np.empty(b_out.shape[0])
    actor_forward(
        W_in, b_in, W_fb, W_out, b_out, leak, s, u_prev, hidden_outputs(u_prev), u_new, x_new, o_new
    )
    return u_new, o_new


@njit(cache=True)
def update_traces(C, c_bias, dy, inp):
    """Causality traces of one layer, in place (bias = connection from a constant input 1):

        C[j,i]    = (1 - |dy_j|) * C[j,i]    + dy_j * inp_i
        c_bias[j] = (1 - |dy_j|) * c_bias[j] + dy_j
    """
    keep = 1.0 - np.abs(dy)
    for i in range(C.shape[1]):  # column by column: C is column-major
        inp_i = inp[i]
        for j in range(C.shape[0]):
            C[j, i] = keep[j] * C[j, i] + dy[j] * inp_i
    for j in range(C.shape[0]):
        c_bias[j] = keep[j] * c_bias[j] + dy[j]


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
def actor_act(W_in, b_in, W_fb, W_out, b_out, C_in, c_b_in, C_out, c_b_out, u, x, o, leak, s):
    """Advance the actor one step on input s, in place, and update its traces.

        u, x, o <- actor_forward(...)              (see actor_forward)
        dx = x_t - x_{t-1},  do = o_t - o_{t-1}
        C_in[j,i]  = (1 - |dx_j|) C_in[j,i]  + dx_j s_i      c_b_in[j]  likewise with s_i = 1
        C_out[k,j] = (1 - |do_k|) C_out[k,j] + do_k x_j,t    c_b_out[k] likewise with x_j = 1

    Returns mean_k |do_k|, the size of the output change (a direct measure of exploration).
    """
    u_new = np.empty_like(u)
    x_new = np.empty_like(x)
    o_new = np.empty_like(o)
    actor_forward(W_in, b_in, W_fb, W_out, b_out, leak, s, u, x, u_new, x_new, o_new)
    dx = x_new - x
    do = o_new - o
    update_traces(C_in, c_b_in, dx, s)
    update_traces(C_out, c_b_out, do, x_new)
    u[:] = u_new
    x[:] = x_new
    o[:] = o_new
    return np.mean(np.abs(do))


@njit(cache=True)
def actor_learn(W_in, b_in, W_out, b_out, C_in, c_b_in, C_out, c_b_out, rate, bias_rate):
    """Actor update on every trained connection:  W += rate * C,  b += bias_rate * c_b,
    rate = eta_actor * TD_t, bias_rate = rate * actor_bias_eta_scale (0 freezes the biases).
    The feedback weights W_fb are never trained."""
    add_scaled_matrix(W_in, C_in, rate)
    add_scaled_matrix(W_out, C_out, rate)
    if bias_rate != 0.0:
        add_scaled_vector(b_in, c_b_in, bias_rate)
        add_scaled_vector(b_out, c_b_out, bias_rate)


# ----------------------------------------------------------------------------- critic


@njit(cache=True)
def critic_value(Wc_in, bc_in, wc_out, bc_out, offset, s, h):
    """V(s) of the layered critic; writes its hidden outputs into h.

        h_j = f(Wc_in[j] . s + bc_in[j]),   V(s) = wc_out . h + bc_out + offset
    """
    matvec(Wc_in, s, h)
    for j in range(h.shape[0]):
        h[j] = squash(h[j] + bc_in[j])
    return dot(wc_out, h) + bc_out[0] + offset


@njit(cache=True)
def accumulate_critic_gradient(decay, wc_out, h, s, e_W_in, e_b_in, e_w_out, e_b_out):
    """Eligibility e <- decay * e + dV(s)/dw, decay = gamma * lambda, h = hidden outputs at s.

        dV/dwc_out[j]  = h_j                  dV/dbc_out = 1
        dV/dWc_in[j,i] = wc_out[j] f'_j s_i   dV/dbc_in[j] = wc_out[j] f'_j
        f'_j = (0.5 + h_j) (0.5 - h_j)        (the logistic's sigma (1 - sigma))
    """
    n_hidden = h.shape[0]
    back = np.empty(n_hidden)
    for j in range(n_hidden):
        back[j] = wc_out[j] * (0.5 + h[j]) * (0.5 - h[j])
    for i in range(e_W_in.shape[1]):  # column by column: e_W_in is column-major
        s_i = s[i]
        for j in range(n_hidden):
            e_W_in[j, i] = decay * e_W_in[j, i] + back[j] * s_i
    for j in range(n_hidden):
        e_b_in[j] = decay * e_b_in[j] + back[j]
        e_w_out[j] = decay * e_w_out[j] + h[j]
    e_b_out[0] = decay * e_b_out[0] + 1.0


@njit(cache=True)
def critic_learn(Wc_in, bc_in, wc_out, bc_out, e_W_in, e_b_in, e_w_out, e_b_out, rate, bias_rate):
    """Critic update along its eligibility:  w += rate * e,  rate = eta_critic * TD_t, except
    the output bias:  bc_out += bias_rate * e_b_out,  bias_rate = rate * critic_bias_eta_scale."""
    add_scaled_matrix(Wc_in, e_W_in, rate)
    add_scaled_vector(bc_in, e_b_in, rate)
    add_scaled_vector(wc_out, e_w_out, rate)
    add_scaled_vector(bc_out, e_b_out, bias_rate)


# ----------------------------------------------------------------------------- fused steps


@njit(cache=True)
def act_and_evaluate(
    W_in, b_in, W_fb, W_out, b_out, C_in, c_b_in, C_out, c_b_out, u, x, o,
    Wc_in, bc_in, wc_out, bc_out, e_W_in, e_b_in, e_w_out, e_b_out,
    leak, decay, offset, s,
):  # fmt: skip
    """Act on s (actor step + traces), then V(s) and e <- decay * e + dV(s)/dw.

    Returns (V(s), mean |do|). Used at an episode start and inside `observe_step`.
    """
    output_change = actor_act(
        W_in, b_in, W_fb, W_out, b_out, C_in, c_b_in, C_out, c_b_out, u, x, o, leak, s
    )
    h = np.empty(bc_in.shape[0])
    value = critic_value(Wc_in, bc_in, wc_out, bc_out, offset, s, h)
    accumulate_critic_gradient(decay, wc_out, h, s, e_W_in, e_b_in, e_w_out, e_b_out)
    return value, output_change


@njit(cache=True)
def observe_step(
    W_in, b_in, W_fb, W_out, b_out, C_in, c_b_in, C_out, c_b_out, u, x, o,
    Wc_in, bc_in, wc_out, bc_out, e_W_in, e_b_in, e_w_out, e_b_out,
    leak, decay, offset, actor_eta, actor_bias_eta_scale, critic_eta, critic_bias_eta_scale,
    gamma, value, reward, s_next, discount, last, learn,
):  # fmt: skip
    """One learner step after the environment answered: TD, learn, then act on s_{t+1}.

        1) TD_t = r_{t+1} + gamma * discount * V(s_{t+1}) - V(s_t)   (current critic weights;
           `value` is the cached V(s_t))
        2) if learn:  W += eta_actor TD_t C_t  (actor; biases at eta_actor * bias scale),
                      w += eta_critic TD_t e_t  (critic; output bias at eta_critic * its scale)
        3) if not last:  act on s_{t+1} (new hidden state, outputs, traces) and compute
           V(s_{t+1}) and its gradient with the updated critic, for the next TD.

    Returns (TD_t, V(s_{t+1}) before the update, V(s_{t+1}) after it, mean |do|); on the
    last step nothing acts: the last two are V(s_{t+1}) before the update and 0.
    """
    h = np.empty(bc_in.shape[0])
    value_next = critic_value(Wc_in, bc_in, wc_out, bc_out, offset, s_next, h)
    td = reward + gamma * discount * value_next - value
    if learn:
        actor_learn(W_in, b_in, W_out, b_out, C_in, c_b_in, C_out, c_b_out, actor_eta * td,
                    actor_eta * actor_bias_eta_scale * td)
        critic_learn(Wc_in, bc_in, wc_out, bc_out, e_W_in, e_b_in, e_w_out, e_b_out,
                     critic_eta * td, critic_eta * critic_bias_eta_scale * td)
    if last:
        return td, value_next, value_next, 0.0
    new_value, output_change = act_and_evaluate(
        W_in, b_in, W_fb, W_out, b_out, C_in, c_b_in, C_out, c_b_out, u, x, o,
        Wc_in, bc_in, wc_out, bc_out, e_W_in, e_b_in, e_w_out, e_b_out,
        leak, decay, offset, s_next,
    )  # fmt: skip
    return td, value_next, new_value, output_change
