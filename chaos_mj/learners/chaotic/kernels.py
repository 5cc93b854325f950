"""Numba kernels of the chaotic learner's hot loop: one call per step.

The specification is `chaos_mj.learners.chaotic.reference` (equations, symbols); these are
its fast path, tested step for step against it. Rules (fixed summation order, no fastmath,
column-major matrices, named tuples of arrays) as in `chaos_mj.learners.shared_kernels`,
whose actor forward pass and critic kernels are used here.

Arguments: `ChaoticActor` (the actor's arrays), `shared_kernels.Critic` (the critic's) and
`ChaoticParams` (the constants of a run); their field names are the state-dict keys and
config fields. Notation of one step t:

    actor   u_t = (1 - 1/tau) u_{t-1} + (1/tau) (W_in s_t + b_in + W_fb x_{t-1} - alpha_r R_t)
            R_t = k_r R_{t-1} + x_{t-1}    (refractoriness; with alpha_r = 0, R is not kept)
            x_t = f(u_t),  o_t = f(W_out x_t + b_out)
    traces  C[j,i] <- (1 - |dy_j|) C[j,i] + dy_j in_i     (dy = y_t - y_{t-1}; bias: in_i = 1)
    TD_t = r_{t+1} + gamma * discount * V(s_{t+1}) - V(s_t)
    TD^T_t = r_{t+1} + gamma * discount * V_T(s_{t+1}) - V_T(s_t)   (the target critic's;
             = TD_t at critic_target_rate rho = 1; with actor_value_max V and V_T are each
             max(V, V_T) here)
    actor   w_j += (-eta_s k TD^T_t + eta_f [sigma_j < sigma_min]) d ln sigma_j / dw_j
                                                    (k = kappa_s if TD^T_t > 0, else 1)
                                                    (sensitivity learning; off at eta_s = eta_f = 0)
            W += actor_eta TD^T_t C_t               critic  w += critic_eta TD_t e_t
    target  theta_T += rho (theta - theta_T)        (at rho = 1 the target is the critic;
                                                    with critic_target_follows_goal only
                                                    where r_{t+1} > 0)
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from chaos_mj.learners import shared_kernels as shared

# Kept importable from here (their home was this module before the learners shared them;
# the kernels taking arrays now take the named tuples).
from chaos_mj.learners.shared_kernels import (  # noqa: F401
    accumulate_critic_gradient, actor_dynamics, actor_forward, add_scaled_matrix,
    add_scaled_vector, critic_learn, critic_value, dot, hidden_outputs, matvec, squash,
)

ChaoticActor = namedtuple("ChaoticActor", [
    "W_in", "b_in", "W_fb", "W_out", "b_out",  # weights (W_fb: only sensitivity learning)
    "C_in", "c_b_in", "C_out", "c_b_out",      # causality traces
    "u", "x", "o",                             # internal state, hidden outputs, outputs
    "R",                                       # refractory record of the hidden outputs
    "s_last", "x_before",                      # s_t, x_{t-1} of the latest step (kept if on)
    "target_W_in", "target_b_in",              # the target critic the actor learns from
    "target_w_out", "target_b_out",            # (= the critic at critic_target_rate 1)
])  # fmt: skip
"""The chaotic actor's arrays, named as in the state dict."""

ChaoticParams = namedtuple("ChaoticParams", [
    "leak", "decay", "critic_value_offset", "actor_eta", "actor_bias_eta_scale",
    "critic_eta", "critic_bias_eta_scale", "gamma", "refractoriness", "refractory_decay",
    "actor_output_eta_scale", "sensitivity_eta", "sensitivity_floor", "sensitivity_floor_eta",
    "sensitivity_better_scale", "critic_negative_td_scale", "critic_target_rate",
    "target_follows_goal", "actor_value_max",
])  # fmt: skip
"""Constants of a run: leak = 1/tau, decay = gamma * critic_lambda, target_follows_goal and
actor_value_max the config's critic_target_follows_goal and actor_value_max as 1.0 / 0.0,
the rest config fields."""


@njit(cache=True, inline="always")
def refractory_forward(actor, params, s, prev, R, new):
    """One actor step from `prev` (fields u, x) on s into `new` (u, x, o), with the
    refractory record R (R_{t-1} in, R_t out, in place):

        R_t = k_r R_{t-1} + x_{t-1}
        u_t = (1 - leak) u_{t-1} + leak (W_in s_t + (b_in - alpha_r R_t) + W_fb x_{t-1})

    i.e. `shared_kernels.actor_forward` with the biases b_in - alpha_r R_t. With alpha_r = 0
    it is actor_forward itself and R is left as it is (0)."""
    if params.refractoriness == 0.0:
        shared.actor_forward(actor, params.leak, s, prev, new)
        return
    bias = np.empty(R.shape[0])
    for j in range(R.shape[0]):
        R[j] = params.refractory_decay * R[j] + prev.x[j]
        bias[j] = actor.b_in[j] - params.refractoriness * R[j]
    weights = shared.ActorWeights(actor.W_in, bias, actor.W_fb, actor.W_out, actor.b_out)
    shared.actor_forward(weights, params.leak, s, prev, new)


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


@njit(cache=True, inline="always")
def actor_act(actor, params, s):
    """Advance the actor one step on input s, in place, and update its traces.

        u, x, o, R <- refractory_forward(...)
        dx = x_t - x_{t-1},  do = o_t - o_{t-1}
        C_in[j,i]  = (1 - |dx_j|) C_in[j,i]  + dx_j s_i      c_b_in[j]  likewise with s_i = 1
        C_out[k,j] = (1 - |do_k|) C_out[k,j] + do_k x_j,t    c_b_out[k] likewise with x_j = 1

    Returns mean_k |do_k|, the size of the output change (a direct measure of exploration).
    """
    new = shared.empty_step(actor)
    if sensitivity_on(params):  # the inputs of this step, for its TD's sensitivity step
        actor.s_last[:] = s
        actor.x_before[:] = actor.x
    refractory_forward(actor, params, s, actor, actor.R, new)
    dx = new.x - actor.x
    do = new.o - actor.o
    update_traces(actor.C_in, actor.c_b_in, dx, s)
    update_traces(actor.C_out, actor.c_b_out, do, new.x)
    shared.keep_state(actor, new)
    return np.mean(np.abs(do))


@njit(cache=True)
def sensitivity_learn(actor, rate, floor, floor_rate, leak):
    """Sensitivity learning of the hidden neurons, in place; rate = -eta_s * TD_t (times
    kappa_s = sensitivity_better_scale if TD_t > 0):

        n2_j = sum_i W_in[j,i]^2 + sum_i W_fb[j,i]^2        (0 -> its 1 / n2_j is taken as 0)
        sigma_j = f'(u_j) sqrt(n2_j) leak                   (the step's u_t)
        r_j = rate + (floor_rate if sigma_j < floor else 0)
        W_in[j,i] += r_j * (W_in[j,i] / n2_j - 2 leak x_j s_i)       s = s_last (s_t)
        W_fb[j,i] += r_j * (W_fb[j,i] / n2_j - 2 leak x_j xb_i)      xb = x_before (x_{t-1})

    the bracket being d ln sigma_j / dw_ji (`chaos_mj.learners.chaotic.reference`)."""
    W_in, W_fb, x = actor.W_in, actor.W_fb, actor.x
    n_h = x.shape[0]
    n2 = np.zeros(n_h)
    for i in range(W_in.shape[1]):
        for j in range(n_h):
            n2[j] += W_in[j, i] * W_in[j, i]
    for i in range(W_fb.shape[1]):
        for j in range(n_h):
            n2[j] += W_fb[j, i] * W_fb[j, i]
    inv = np.empty(n_h)
    pull = np.empty(n_h)
    rates = np.empty(n_h)
    for j in range(n_h):
        inv[j] = 1.0 / n2[j] if n2[j] > 0.0 else 0.0
        pull[j] = 2.0 * leak * x[j]
        sigma = (0.5 + x[j]) * (0.5 - x[j]) * np.sqrt(n2[j]) * leak
        rates[j] = rate + (floor_rate if sigma < floor else 0.0)
    for i in range(W_in.shape[1]):
        s_i = actor.s_last[i]
        for j in range(n_h):
            W_in[j, i] += rates[j] * (W_in[j, i] * inv[j] - pull[j] * s_i)
    for i in range(W_fb.shape[1]):
        xb_i = actor.x_before[i]
        for j in range(n_h):
            W_fb[j, i] += rates[j] * (W_fb[j, i] * inv[j] - pull[j] * xb_i)


@njit(cache=True, inline="always")
def sensitivity_on(params):
    """Whether sensitivity learning runs (and s_t, x_{t-1} are kept for it)."""
    return params.sensitivity_eta != 0.0 or params.sensitivity_floor_eta != 0.0


@njit(cache=True, inline="always")
def actor_learn(actor, rate, bias_rate, output_scale):
    """Actor update on every trained connection:  W += rate * C,  b += bias_rate * c_b,
    rate = actor_eta * TD_t, bias_rate = rate * actor_bias_eta_scale (0 freezes the biases),
    the output layer's two times output_scale = actor_output_eta_scale (1: one rate).
    The feedback weights W_fb are not trained by the traces (only by `sensitivity_learn`)."""
    shared.add_scaled_matrix(actor.W_in, actor.C_in, rate)
    shared.add_scaled_matrix(actor.W_out, actor.C_out, rate * output_scale)
    if bias_rate != 0.0:
        shared.add_scaled_vector(actor.b_in, actor.c_b_in, bias_rate)
        shared.add_scaled_vector(actor.b_out, actor.c_b_out, bias_rate * output_scale)


@njit(cache=True, inline="always")
def target_critic(actor, critic):
    """The target critic as a `shared_kernels.Critic` (its weights; the eligibilities are the
    critic's, which nothing reads through it)."""
    return shared.Critic(actor.target_W_in, actor.target_b_in, actor.target_w_out,
                         actor.target_b_out, critic.elig_W_in, critic.elig_b_in,
                         critic.elig_w_out, critic.elig_b_out)


@njit(cache=True, inline="always")
def target_value_of(actor, critic, params, s, value):
    """V_T(s); `value` (the critic's V(s)) itself at rho = 1, where the target is the critic."""
    if params.critic_target_rate == 1.0:
        return value
    h = np.empty(critic.critic_b_in.shape[0])
    return shared.critic_value(target_critic(actor, critic), params.critic_value_offset, s, h)


@njit(cache=True)
def follow_matrix(T, W, rho):
    """T += rho (W - T), elementwise, column by column (both column-major)."""
    for i in range(T.shape[1]):
        for j in range(T.shape[0]):
            T[j, i] += rho * (W[j, i] - T[j, i])


@njit(cache=True)
def follow_vector(t, w, rho):
    """t += rho (w - t), elementwise."""
    for i in range(t.shape[0]):
        t[i] += rho * (w[i] - t[i])


@njit(cache=True, inline="always")
def target_follow(actor, critic, rho):
    """theta_T += rho (theta - theta_T) for the four critic weights. At rho = 1 nothing: the
    target is the critic itself, never read here, and the learner's state dict writes it as a
    copy of the critic (theta_T + (theta - theta_T) need not round to theta)."""
    if rho == 1.0:
        return
    follow_matrix(actor.target_W_in, critic.critic_W_in, rho)
    follow_vector(actor.target_b_in, critic.critic_b_in, rho)
    follow_vector(actor.target_w_out, critic.critic_w_out, rho)
    follow_vector(actor.target_b_out, critic.critic_b_out, rho)


@njit(cache=True, inline="always")
def act_and_evaluate(actor, critic, params, s):
    """Act on s (actor step + traces), then V(s) and e <- decay * e + dV(s)/dw, and V_T(s).

    Returns (V(s), V_T(s), mean |do|). Used at an episode start and inside `observe_step`.
    """
    output_change = actor_act(actor, params, s)
    value = shared.critic_evaluate(critic, params.decay, params.critic_value_offset, s)
    return value, target_value_of(actor, critic, params, s, value), output_change


@njit(cache=True, inline="always")
def observe_step(actor, critic, params, value, target_value, reward, s_next, discount, last,
                 learn):
    """One learner step after the environment answered: TD, learn, then act on s_{t+1}.

        1) TD_t = r_{t+1} + gamma * discount * V(s_{t+1}) - V(s_t)   (current critic weights;
           `value` is the cached V(s_t))
        2) if learn:  TD^T_t = r_{t+1} + gamma * discount * V_T(s_{t+1}) - V_T(s_t) (the
                      target critic; `target_value` is the cached V_T(s_t); TD^T_t = TD_t at
                      critic_target_rate 1; with actor_value_max each V_T is max(V, V_T)),
                      the sensitivity step on TD^T_t
                      (`sensitivity_learn`, if on), then
                      W += actor_eta TD^T_t C_t  (actor; biases at actor_eta * bias scale,
                      the output layer times actor_output_eta_scale),
                      w += critic_eta k TD_t e_t  (critic; output bias at critic_eta * its
                      scale; k = critic_negative_td_scale if TD_t < 0, else 1),
                      theta_T += rho (theta - theta_T)  (`target_follow`; with
                      critic_target_follows_goal only if r_{t+1} > 0)
        3) if not last:  act on s_{t+1} (new hidden state, outputs, traces) and compute
           V(s_{t+1}) and its gradient with the updated critic, for the next TD, and V_T(s_{t+1}).

    Returns (TD_t, V(s_{t+1}) before the update, V(s_{t+1}) after it, V_T(s_{t+1}) after it,
    mean |do|); on the last step nothing acts: the last three are V(s_{t+1}) before the
    update, `target_value` and 0.
    """
    td, value_next = shared.td_error(critic, params.critic_value_offset, params.gamma, value,
                                     reward, s_next, discount)
    if learn:
        actor_td = td
        if params.critic_target_rate != 1.0:
            target_next = target_value_of(actor, critic, params, s_next, value_next)
            if params.actor_value_max != 0.0:
                actor_td = (reward + params.gamma * discount * max(value_next, target_next)
                            - max(value, target_value))
            else:
                actor_td = reward + params.gamma * discount * target_next - target_value
        if sensitivity_on(params):
            better = params.sensitivity_better_scale if actor_td > 0.0 else 1.0
            sensitivity_learn(actor, -params.sensitivity_eta * better * actor_td,
                              params.sensitivity_floor,
                              params.sensitivity_floor_eta, params.leak)
        actor_learn(actor, params.actor_eta * actor_td,
                    params.actor_eta * params.actor_bias_eta_scale * actor_td,
                    params.actor_output_eta_scale)
        critic_td = td * params.critic_negative_td_scale if td < 0.0 else td
        shared.critic_learn(critic, params.critic_eta * critic_td,
                            params.critic_eta * params.critic_bias_eta_scale * critic_td)
        if params.target_follows_goal == 0.0 or reward > 0.0:
            target_follow(actor, critic, params.critic_target_rate)
    if last:
        return td, value_next, value_next, target_value, 0.0
    new_value, new_target_value, output_change = act_and_evaluate(actor, critic, params, s_next)
    return td, value_next, new_value, new_target_value, output_change


# ----------------------------------------------------------------------------- entry points
# From Python, plain tuples (2.5 us a step faster to dispatch than the named ones, see
# shared_kernels): the learner passes tuple(actor) etc.; the named tuples are rebuilt here in
# their own field order, at no cost.


@njit(cache=True)
def act_and_evaluate_flat(actor, critic, params, s):
    """`act_and_evaluate` on tuple(ChaoticActor), tuple(Critic), tuple(ChaoticParams)."""
    return act_and_evaluate(ChaoticActor(*actor), shared.Critic(*critic), ChaoticParams(*params),
                            s)


@njit(cache=True)
def observe_step_flat(actor, critic, params, value, target_value, reward, s_next, discount,
                      last, learn):
    """`observe_step` on tuple(ChaoticActor), tuple(Critic), tuple(ChaoticParams)."""
    return observe_step(ChaoticActor(*actor), shared.Critic(*critic), ChaoticParams(*params),
                        value, target_value, reward, s_next, discount, last, learn)


@njit(cache=True)
def dynamics_flat(actor, params, s, u_prev, R_prev):
    """The actor as a pure map of its state (u, R): (u_{t-1}, R_{t-1}) -> (u_t, R_t, o_t),
    with x_{t-1} = f(u_{t-1}). Allocates its results, changes nothing (Lyapunov measures);
    takes tuple(ChaoticActor) and tuple(ChaoticParams)."""
    actor, params = ChaoticActor(*actor), ChaoticParams(*params)
    new = shared.empty_step(actor)
    prev = shared.HiddenState(u_prev, shared.hidden_outputs(u_prev), new.o)  # prev.o unread
    R = R_prev.copy()
    refractory_forward(actor, params, s, prev, R, new)
    return new.u, R, new.o
