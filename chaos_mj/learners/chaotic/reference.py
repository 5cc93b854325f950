"""Plain-numpy reference of the chaotic learner (Shibata & Goto, RLDM 2017): its equations,
written for clarity. `chaos_mj.learners.chaotic.kernels` is the fast path, tested step for
step against `ChaoticReference` (tests/test_reference.py).

Equations (one control step t; shared parts, f and the critic, in `chaos_mj.learners.reference`)
------------------------------------------------------------------------------------------------

Chaotic actor, acting on s_t (W_fb ~ U[-a, a] large enough for chaos, trained only by the
sensitivity step below)::

    R_t = k_r R_{t-1} + x_{t-1}                (refractoriness; only if alpha_r > 0, else R = 0)
    u_t = (1 - 1/tau) u_{t-1} + (1/tau) (W_in s_t + b_in + W_fb x_{t-1} - alpha_r R_t)
    x_t = f(u_t)
    o_t = f(W_out x_t + b_out)
    a_t = o_t                                  with action bounds [-0.5, 0.5] (the default)
    a_t = low + (o_t + 0.5) (high - low)       with other bounds [low, high]

Causality traces, updated on every action (C = 0 at every episode start)::

    dx_t = x_t - x_{t-1},   do_t = o_t - o_{t-1}
    C_in  <- (1 - |dx_t|) * C_in  + dx_t s_t^T        c_b_in  <- (1 - |dx_t|) * c_b_in  + dx_t
    C_out <- (1 - |do_t|) * C_out + do_t x_t^T        c_b_out <- (1 - |do_t|) * c_b_out + do_t

(``(1 - |dy|) * C`` scales row j by 1 - |dy_j|.) Learning, when TD_t arrives (before acting
on s_{t+1}; traces up to step t)::

    W_in  += eta_a TD_t C_in             b_in  += eta_a kappa_a TD_t c_b_in
    W_out += eta_a TD_t C_out nu_a       b_out += eta_a kappa_a TD_t c_b_out nu_a

Sensitivity learning (only if eta_s > 0 or eta_f > 0; before the traces' update, at TD_t). A
hidden neuron's sensitivity is the gain of x_j,t over this step's inputs z_t = (s_t, x_{t-1})
through its weights w_j = (W_in[j], W_fb[j]) (Shibata et al., Neural Networks 2021)::

    sigma_j = f'(u_j,t) |w_j| / tau
    d ln sigma_j / dw_ji = w_ji / |w_j|^2 - (2 / tau) x_j,t z_i    (f''/f' = -2 f; the path
                                                                     through u_{t-1} left out)
    w_ji += r_j d ln sigma_j / dw_ji                                (W_in and W_fb), with
    r_j = -eta_s k TD_t + eta_f [sigma_j < sigma_min]   ([.] 1 if true, else 0; k = kappa_s
                                                        if TD_t > 0, else 1)

TD_t < 0 raises the sensitivity (the dynamics diverge more: exploration where things went
worse than expected), TD_t > 0 lowers it (they converge: what went better is repeated), as
sensitivity-controlled RL (Shibata 2025); the floor (sensitivity adjustment learning) raises
any neuron's sensitivity that has fallen below sigma_min. s_t and x_{t-1} are kept as s_last
and x_before.

The critic (`chaos_mj.learners.reference`) steps on k_c TD_t instead of TD_t when TD_t < 0
(k_c = 1, the plain critic, by default): it lowers its values k_c times as fast as it raises
them::

    w += eta_c k_c TD_t e_t  (TD_t < 0),    w += eta_c TD_t e_t  (TD_t >= 0)   for every
                                                                  critic weight (bc_out: x kappa_c)

The actor learns on the TD error of a target critic V_T, a copy of the critic (its four
weights theta_T) that follows it slowly (rho = critic_target_rate; at rho = 1 the target is
the critic, TD^T_t = TD_t, and the state dict holds a copy of the critic as theta_T).
Everywhere above where the actor learns (its traces' step and the sensitivity step) TD_t is
TD^T_t::

    TD^T_t = r_{t+1} + gamma d_{t+1} V_T(s_{t+1}) - V_T(s_t)     (theta_T before its step; V_T
                                                                 of s_t cached when acting)
    theta_T += rho (theta - theta_T)                             (after the critic's step;
                                                                 with critic_target_follows_goal
                                                                 only where r_{t+1} > 0)

With actor_value_max the actor learns instead on the larger of the two values,
Phi(s) = max(V(s), V_T(s)) (V of s_{t+1} with the critic's weights before its step, as TD_t's)::

    TD^A_t = r_{t+1} + gamma d_{t+1} Phi(s_{t+1}) - Phi(s_t)

The reported output change is mean_k |do_t,k|.

Symbols (beyond those of `chaos_mj.learners.reference`)
-------------------------------------------------------

    symbol      code name                       shape          meaning
    C_in        C_in                            (n_h, n_in)    traces of W_in
    c_b_in      c_b_in                          (n_h,)         traces of b_in
    C_out       C_out                           (n_out, n_h)   traces of W_out
    c_b_out     c_b_out                         (n_out,)       traces of b_out
    a           config feedback_weight_scale                   scale of W_fb
    R_t         R                               (n_h,)         refractory record of x
    alpha_r     config refractoriness                          its weight (0: off)
    k_r         config refractory_decay                        its decay
    eta_a       config actor_eta                               actor's learning rate
    kappa_a     config actor_bias_eta_scale                    factor on eta_a for the biases
    nu_a        config actor_output_eta_scale                  factor on eta_a for W_out, b_out
    eta_s       config sensitivity_eta                         rate of sensitivity learning
    sigma_min   config sensitivity_floor                       the sensitivity's floor
    eta_f       config sensitivity_floor_eta                   rate of the floor's step
    kappa_s     config sensitivity_better_scale                factor on eta_s when TD_t > 0
    k_c         config critic_negative_td_scale                factor on the critic's step when TD_t < 0
    rho         config critic_target_rate                      rate at which the target follows
    theta_T     target_W_in, target_b_in,       as the critic  the target critic's weights
                target_w_out, target_b_out
    V_T(s_t)    target_value                                   cached V_T of the latest s_t
    sigma_j     (not stored)                                   sensitivity of hidden neuron j
    s_last      s_last                          (n_in,)        s_t, kept for TD_t's sensitivity step
    x_before    x_before                        (n_h,)         x_{t-1}, likewise
    a_t         last_action                     (n_out,)       action
    low, high   action_low, action_high         (n_out,)       action bounds
    mean|do_t|  last_output_change                             size of the output change
"""

from __future__ import annotations

import numpy as np

from chaos_mj.learners.reference import (CRITIC_WEIGHTS, ReferenceLearner, critic_value,
                                         f_prime, forward)

TRACES = (("W_in", "C_in", "c_b_in", "b_in"), ("W_out", "C_out", "c_b_out", "b_out"))
"""(weight, its trace, bias trace, bias) of each trained layer."""


def trace_step(C, c_bias, dy, inp):
    """(C, c_bias) after one step: (1 - |dy|) C + dy inp^T, (1 - |dy|) c_bias + dy."""
    keep = 1.0 - np.abs(dy)
    return keep[:, None] * C + np.outer(dy, inp), keep * c_bias + dy


class ChaoticReference(ReferenceLearner):
    """The chaotic learner in numpy: begin_episode, observe, state_dict as
    `ChaoticActorCritic`'s, from one of its state dicts (and its action bounds)."""

    EPISODE_BUFFERS = ("C_in", "c_b_in", "C_out", "c_b_out")
    HIDDEN_BUFFERS = ("u", "x", "o", "R")
    CRITIC_BIAS_SCALE = "critic_bias_eta_scale"
    SCALARS = ReferenceLearner.SCALARS + ("target_value",)

    def __init__(self, config, state: dict, action_bounds=(-0.5, 0.5)):
        super().__init__(config, state)
        self.low, self.high = (np.asarray(b, dtype=np.float64) for b in action_bounds)

    def _act(self, s) -> float:
        p, cfg = self.p, self.config
        if self._sensitivity_on():
            p["s_last"], p["x_before"] = np.array(s, dtype=np.float64), p["x"].copy()
        weights = p
        if cfg.refractoriness != 0.0:  # a neuron's own past outputs hold it back
            p["R"] = cfg.refractory_decay * p["R"] + p["x"]
            weights = {**p, "b_in": p["b_in"] - cfg.refractoriness * p["R"]}
        u, x, o = forward(weights, cfg.tau, s, p["u"], p["x"])
        dx, do = x - p["x"], o - p["o"]
        p["C_in"], p["c_b_in"] = trace_step(p["C_in"], p["c_b_in"], dx, s)
        p["C_out"], p["c_b_out"] = trace_step(p["C_out"], p["c_b_out"], do, x)
        p["u"], p["x"], p["o"] = u, x, o
        return float(np.mean(np.abs(do)))

    def _learn_actor(self, td) -> None:
        cfg, p = self.config, self.p
        if self._sensitivity_on():
            self._learn_sensitivity(td)
        for weight, trace, bias_trace, bias in TRACES:
            layer = cfg.actor_output_eta_scale if weight == "W_out" else 1.0
            p[weight] = p[weight] + cfg.actor_eta * td * layer * p[trace]
            p[bias] = (p[bias]
                       + cfg.actor_eta * cfg.actor_bias_eta_scale * td * layer * p[bias_trace])

    def _target(self) -> dict:
        """The target critic's weights, keyed as the critic's."""
        return {key: self.p[key.replace("critic_", "target_")] for key in CRITIC_WEIGHTS}

    def _target_on(self) -> bool:
        """Whether the target is a critic of its own (rho < 1), not the critic itself."""
        return self.config.critic_target_rate != 1.0

    def _evaluate(self, s):
        """V(s) and the eligibility's step (the critic's), and V_T(s) cached."""
        value = super()._evaluate(s)
        self.target_value = (critic_value(self._target(), self.config.critic_value_offset,
                                          s)[0] if self._target_on() else value)
        return value

    def _actor_td(self, reward, s_next, discount, td, value_next) -> float:
        """TD^T_t, or TD^A_t on Phi = max(V, V_T) (TD_t itself at rho = 1)."""
        cfg = self.config
        if not self._target_on():
            return td
        target_next = critic_value(self._target(), cfg.critic_value_offset, s_next)[0]
        if cfg.actor_value_max:
            return (reward + cfg.gamma * discount * max(value_next, target_next)
                    - max(self.value, self.target_value))
        return reward + cfg.gamma * discount * target_next - self.target_value

    def _critic_stepped(self, reward) -> None:
        """theta_T += rho (theta - theta_T), after every step, or with critic_target_follows_goal
        after a step with a positive reward only (at rho = 1 the target is the critic:
        nothing)."""
        if not self._target_on() or (self.config.critic_target_follows_goal and reward <= 0.0):
            return
        rho = self.config.critic_target_rate
        for key in CRITIC_WEIGHTS:
            target = key.replace("critic_", "target_")
            self.p[target] = self.p[target] + rho * (self.p[key] - self.p[target])

    def state_dict(self) -> dict[str, np.ndarray]:
        """As the learner's: at rho = 1 the target written as a copy of the critic."""
        d = super().state_dict()
        if not self._target_on():
            for key in CRITIC_WEIGHTS:
                d[key.replace("critic_", "target_")] = d[key].copy()
            d["target_value"] = d["value"].copy()
        return d

    def _critic_td(self, td) -> float:
        """k TD_t on a negative TD error (k = critic_negative_td_scale), else TD_t."""
        return td * self.config.critic_negative_td_scale if td < 0.0 else td

    def _sensitivity_on(self) -> bool:
        return self.config.sensitivity_eta != 0.0 or self.config.sensitivity_floor_eta != 0.0

    def _learn_sensitivity(self, td) -> None:
        """w_j += r_j d ln sigma_j / dw_j for W_in (inputs s_t) and W_fb (x_{t-1})."""
        cfg, p = self.config, self.p
        norm2 = np.sum(p["W_in"] ** 2, axis=1) + np.sum(p["W_fb"] ** 2, axis=1)
        inv = np.where(norm2 > 0.0, 1.0 / np.where(norm2 > 0.0, norm2, 1.0), 0.0)
        pull = 2.0 * p["x"] / cfg.tau
        sigma = f_prime(p["x"]) * np.sqrt(norm2) / cfg.tau
        better = cfg.sensitivity_better_scale if td > 0.0 else 1.0
        rate = -cfg.sensitivity_eta * better * td + np.where(sigma < cfg.sensitivity_floor,
                                                     cfg.sensitivity_floor_eta, 0.0)
        for weight, inputs in (("W_in", p["s_last"]), ("W_fb", p["x_before"])):
            grad = p[weight] * inv[:, None] - np.outer(pull, inputs)
            p[weight] = p[weight] + rate[:, None] * grad

    def action(self):
        o = self.p["o"]
        if np.all(self.low == -0.5) and np.all(self.high == 0.5):
            return o.copy()
        return self.low + (o + 0.5) * (self.high - self.low)
