"""Every number the learner uses: sizes, weight scales, learning rates, gamma, lambda.

`AgentConfig` is a frozen dataclass; each field carries its documentation as a string literal
right under it (``field_docs()`` reads them back, e.g. for ``--help`` or the README).
The dataclass defaults are the ``"default"`` preset. Build configs with `preset`, or from a
file's mapping with `AgentConfig.from_dict`; both validate, and bad input raises `UserError`.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from chaos_mj.errors import UserError
from chaos_mj.learners.config import ConfigFields, choose_preset

__all__ = ["EARLIER_VALUES", "PRESETS", "AgentConfig", "ConfigFields", "field_docs", "preset"]


@dataclasses.dataclass(frozen=True)
class AgentConfig(ConfigFields):
    """Hyper-parameters of the chaotic actor (ChNN) and its layered critic."""

    LABEL = "agent config"

    # --- actor: chaotic neural network, n_inputs -> n_hidden (recurrent) -> n_outputs ---
    n_hidden: int = 100
    """Hidden (recurrent, chaotic) neurons of the actor. Paper: 100."""

    tau: float = 1.5
    """Time constant of the actor's hidden units, >= 1:
    u_t = (1 - 1/tau) u_{t-1} + (1/tau) (W_in s_t + b_in + W_fb x_{t-1}).
    tau = 1 is the paper's form (no leak). Default 1.5: against 2 (the feasibility study's
    best) on ten seeds x 5000 episodes it reached a success of 0.9 in a median 261k env
    steps against 574k, ended at <= 200 last-500 mean steps on 5 seeds against 1, and kept
    the paper's one-step exponent > 0 at every checkpoint (at 2 it is < 0 from the start);
    README "The chaos level"."""

    feedback_weight_scale: float = 3.0
    """a: recurrent weights W_fb ~ U[-a, a], drawn once, never trained by the traces (only by
    sensitivity learning, off by default). Chaos sets in near a = 1.1 in the paper form.
    Default 3 (leaky form); paper form 1.5."""

    refractoriness: float = 0.0
    """alpha_r >= 0: each hidden neuron's refractoriness, as in Aihara's chaotic neuron and the
    refractory ChNN of Shibata's line of work (RiTA 2018): a neuron that has been active is
    held back, u_t = (1 - 1/tau) u_{t-1} + (1/tau) (W_in s_t + b_in + W_fb x_{t-1} -
    alpha_r R_t), with R_t = k_r R_{t-1} + x_{t-1} its decaying record of its own outputs, so
    a constant input cannot hold a neuron in one state. R is part of the dynamics' state
    (hidden_state() is (u, R)). Default 0: off, exactly the network without it (R stays 0)."""

    refractory_decay: float = 0.8
    """k_r in [0, 1): decay of the refractory record R, whose memory is about 1 / (1 - k_r)
    steps (5 at 0.8). Used only when refractoriness > 0."""

    input_weight_scale: float = 2.0
    """Initial actor input weights W_in ~ U[-w, w] (trained). Default 2 (leaky units need
    larger inputs, else the recurrent drive swamps the sensors); paper form 0.5."""

    output_weight_scale: float = 1.0
    """Initial actor output weights W_out ~ U[-w, w] (trained). 1 in both presets."""

    output_weight_correlation: float = 0.0
    """rho in [0, 1): the initial output weights share a row, W_out[k] = sqrt(rho) z_0 +
    sqrt(1 - rho) z_k with every z ~ U[-w, w], so the outputs start correlated by about rho
    (each row keeps the variance of U[-w, w]). For a two-wheeled robot a positive correlation
    means the wheels start mostly in step: the untrained robot drives more than it spins.
    Default 0: independent rows, the paper's draw (z_0 is then not drawn at all)."""

    actor_eta: float = 0.03
    """Actor learning rate: W += actor_eta * TD_t * C_t. Default 0.03 (tuned on the MuJoCo
    task, see README "Learning results"); paper form 0.003."""

    actor_output_eta_scale: float = 0.1
    """Multiplies actor_eta for the output layer (W_out, and b_out on top of
    actor_bias_eta_scale): W_out += actor_eta * actor_output_eta_scale * TD_t * C_out_t. 1
    trains both layers at one rate, as the paper (the paper preset); 0 freezes the read-out
    while W_in learns. Default 0.1, a fixed rate (no schedule): at 1 the read-out's own
    updates keep raising the outputs' jitter once the task is learned and the success drifts
    down (docs/learning_history.md, "The late drift is the actor's own learning"). On ten seeds
    x 5000 episodes (tuned on seeds 6 and 9, checked on the other eight) 0.1 took 10 seeds to a
    success of 0.9, 9 to <= 200 last-500 mean steps and 10 to >= 0.95 frozen, against 10 / 7 /
    7 at 1, but learns later (median 336k env steps to 0.9, against 106k); README "Learning
    results"."""

    actor_bias_eta_scale: float = 0.0
    """Multiplies actor_eta for the actor's biases (trained as connections from a constant
    input 1, with their own traces). 1 trains them like every other connection; 0 freezes
    them at 0. [choice]: the paper trains only the input->hidden and hidden->output weights.
    Default 0, as the paper: a bias trace sums the output changes (a clean, telescoping
    signal), so trained biases drift and drive the wheels whatever the robot sees; on five
    seeds 0 took 4 of 5 to the target of issue 3, against 3 of 5 at 0.2 (README "Learning
    results"). The paper preset keeps 1."""

    sensitivity_eta: float = 0.0
    """eta_s >= 0: sensitivity-controlled learning of the hidden neurons (Shibata, "Dynamic
    Reinforcement Learning for Actors", 2025; sensitivity as in Shibata et al., Neural
    Networks 2021). A hidden neuron's sensitivity sigma_j = f'(u_j) |w_j| / tau is the gain
    of its output over this step's inputs (w_j = its W_in and W_fb rows); each TD error moves
    every w_j along d ln sigma_j / dw_j, w_j -= eta_s TD_t d ln sigma_j / dw_j: a worse
    transition than expected (TD < 0) raises the sensitivity, so the dynamics diverge more
    and explore, a better one lowers it, so they converge and repeat it. The feedback
    weights W_fb learn only through this and sensitivity_floor. Default 0: off, exactly the
    network without it (docs/learning_history.md, "Sensitivity learning": not adopted)."""

    sensitivity_better_scale: float = 1.0
    """kappa_s in [0, 1]: multiplies sensitivity_eta when TD_t > 0 (a transition better than
    expected). 1 is sensitivity-controlled RL as proposed, both ways; 0 keeps only its other
    half, so only a worse transition than expected changes the sensitivity (raises it)."""

    sensitivity_floor: float = 0.0
    """sigma_min >= 0: the sensitivity below which a hidden neuron's sensitivity is raised on
    every learning step, w_j += sensitivity_floor_eta d ln sigma_j / dw_j (sensitivity
    adjustment learning, Shibata et al., Neural Networks 2021, as a floor: it keeps learning
    from converging the dynamics until they are no longer chaotic). Default 0: off."""

    sensitivity_floor_eta: float = 0.0
    """eta_f >= 0: the rate of that floor's step (see sensitivity_floor). Default 0: off."""

    # --- critic: layered net, n_inputs -> n_critic_hidden -> 1 linear value ---
    n_critic_hidden: int = 10
    """Hidden neurons of the critic. Paper: 10."""

    critic_input_weight_scale: float = 0.5
    """Initial critic input->hidden weights ~ U[-w, w]. [choice] 0.5."""

    critic_output_weight_scale: float = 0.5
    """Initial critic hidden->value weights ~ U[-w, w]. [choice] 0.5."""

    critic_eta: float = 0.1
    """Critic learning rate: w += critic_eta * TD_t * e_t (back-propagation on the TD error).
    Default 0.1 (with TD(0.9) eligibility, 0.3 made the critic's output weights blow up on
    this task's ray cells); paper form 0.3."""

    critic_bias_eta_scale: float = 0.1
    """Multiplies critic_eta for the critic's output bias b_out (0 freezes it at 0; 1 trains
    it like every other critic weight, the paper preset). [choice] Its feature is always 1,
    so under TD(lambda) its eligibility grows to 1 / (1 - gamma * lambda) (7.9 at the
    defaults) and a goal step's TD error lifts V everywhere by about critic_eta * 7.9 * TD.
    Default 0.1 brings that step back to a one-step critic's; on five seeds it took 3 of 5,
    against 2 of 5 at 1, to <= 250 mean steps (README "Learning results")."""

    critic_negative_td_scale: float = 1.0
    """Multiplies the critic's step (every weight, its output bias too) on a step whose TD
    error is negative: w += critic_eta * k * TD_t * e_t when TD_t < 0, so the critic raises its
    values at the full rate and lowers them k times as fast. Default 1: the plain TD critic
    (the paper's). Below 1 the critic forgets slowly, meant to keep its values through a
    change of the environment that stops the rewards; screened at 0.1 it does not free a
    trapped policy, and from the start the actor's outputs stop moving and nothing is learned
    (docs/learning_history.md, "A critic that forgets slowly")."""

    critic_target_rate: float = 1.0
    """rho in [0, 1]: the actor learns on the TD error of a target critic, a copy of the critic
    whose weights follow it by theta_T += rho (theta - theta_T) after each critic step (the
    target networks of DQN and TD3, here for the actor's reinforcement):
    TD^T_t = r_{t+1} + gamma d_{t+1} V_T(s_{t+1}) - V_T(s_t). The critic itself learns on its
    own TD as before. Below 1 the actor keeps what the critic knew for about 1/rho learning
    steps after the critic has unlearnt it, e.g. when an environment change stops the
    rewards; 0 holds the target where it is. A new learner's target starts with a zero
    read-out (V_T = 0: the actor first learns on the rewards alone; see
    critic_target_starts_as_critic); one loaded from a
    checkpoint saved before this field starts as that checkpoint's critic. Default 1: the
    target is the critic, and the actor learns on the critic's own TD (the paper's). Screened
    at 5e-6 at the change it frees neither of the two trapped policies tried, and at 2e-6
    from the start the dynamics converge (docs/learning_history.md, "A target critic for the
    actor")."""

    critic_target_starts_as_critic: bool = False
    """If true (with critic_target_rate rho < 1), a new learner's target critic starts as a
    copy of the drawn critic, read-out too (V_T = V at the start), not with a zero read-out.
    Default false: V_T = 0 at the start. With the memory (critic_target_follows_goal and
    actor_value_max), screened on four seeds: seed 7 still does not learn, and the flip still
    traps seeds 1 and 4 (docs/learning_history.md, "A memory of what was achievable")."""

    critic_target_follows_goal: bool = False
    """If true, the target critic (critic_target_rate rho < 1) follows the critic only after a
    step whose reward is positive (a reached goal), not after every critic step: the target
    is the critic as it was where rewards last came, and holds while none come. Default
    false: it follows after every step. With actor_value_max and rho = 0.02, a memory of
    what was achievable: screened on ten seeds, not adopted (docs/learning_history.md, "A
    memory of what was achievable")."""

    actor_value_max: bool = False
    """If true (with critic_target_rate rho < 1), the actor learns on the TD error of the
    larger of the critic's and the target's values, Phi(s) = max(V(s), V_T(s)):
    TD^A_t = r_{t+1} + gamma d_{t+1} Phi(s_{t+1}) - Phi(s_t). The actor then follows the
    critic wherever it values a state at least as high as the target does, and the target
    where the critic has unlearnt it. Default false: the actor learns on V_T alone (TD^T).
    With critic_target_follows_goal it frees three of five trapped policies at the change,
    and from the start learns the task with shorter paths, but its own policies are trapped
    as often (docs/learning_history.md, "A memory of what was achievable")."""

    critic_lambda: float = 0.9
    """lambda of the critic's TD(lambda) eligibility e <- gamma*lambda*e + dV(s_t)/dw, in [0, 1].
    0 is plain one-step back-propagation toward r + gamma V(s'). Default 0.9; paper form 0."""

    critic_value_offset: float = 0.0
    """Constant added to the critic's linear output: V(s) = w_out . h + b_out + offset."""

    # --- reinforcement learning ---
    gamma: float = 0.97
    """Discount factor in TD_t = r_{t+1} + gamma * discount * V(s_{t+1}) - V(s_t), in [0, 1]."""

    reset_hidden_each_episode: bool = False
    """If true, the actor's hidden state (and previous outputs) are zeroed at every episode
    start. By default the chaotic state carries over between episodes; traces and the
    critic's eligibility are reset at every episode start either way."""

    # ------------------------------------------------------------------
    def validate(self) -> "AgentConfig":
        """Raise `UserError` naming the first bad field; return self so calls can chain."""
        self.check_fields()
        self.check_ranges(positive_ints=("n_hidden", "n_critic_hidden"))
        if self.tau < 1.0:
            raise UserError(f"tau must be >= 1 (1 = no leak), got {self.tau}")
        if not 0.0 <= self.output_weight_correlation < 1.0:
            raise UserError("output_weight_correlation must be in [0, 1), got "
                            f"{self.output_weight_correlation}")
        if not 0.0 <= self.sensitivity_better_scale <= 1.0:
            raise UserError("sensitivity_better_scale must be in [0, 1], got "
                            f"{self.sensitivity_better_scale}")
        if self.critic_target_rate == 1.0 and (self.critic_target_follows_goal
                                                or self.actor_value_max
                                                or self.critic_target_starts_as_critic):
            raise UserError("critic_target_follows_goal, actor_value_max and "
                            "critic_target_starts_as_critic need "
                            "critic_target_rate < 1 (at 1 the target is the critic itself)")
        if not 0.0 <= self.refractory_decay < 1.0:
            raise UserError(f"refractory_decay must be in [0, 1), got {self.refractory_decay}")
        self.check_ranges(
            non_negative=("feedback_weight_scale", "input_weight_scale", "output_weight_scale",
                          "critic_input_weight_scale", "critic_output_weight_scale",
                          "actor_eta", "actor_output_eta_scale", "actor_bias_eta_scale",
                          "critic_eta", "critic_bias_eta_scale", "critic_negative_td_scale",
                          "refractoriness",
                          "sensitivity_eta", "sensitivity_floor", "sensitivity_floor_eta"),
            unit_interval=("gamma", "critic_lambda", "critic_target_rate"),
        )
        return self


def field_docs() -> dict[str, str]:
    """{field: docstring} of AgentConfig (e.g. for ``--help`` or the README)."""
    return AgentConfig.field_docs()


EARLIER_VALUES = {"actor_output_eta_scale": 1.0}
"""Fields added after runs were first recorded, whose default has since changed -> the value
a run made before the field existed trained with (its recorded config lacks the field);
`RunDirectory.read_config` pins it, so such a run resumes and replays as it was made."""


PRESETS: dict[str, AgentConfig] = {
    # Feasibility study's best (METHOD.md sec. 4): leaky units, inputs U[-2,2], a = 3,
    # critic TD(0.9); then tuned on the MuJoCo task: actor eta 0.03 with the actor's biases
    # frozen at 0, critic eta 0.1 with its output bias at 0.1 of it; in issue 15 tau 2 -> 1.5
    # and the read-out at a tenth of the actor's rate. These are the dataclass defaults.
    "default": AgentConfig(),
    # The paper's form exactly as written: no leak, a = 1.5, one-step backprop critic.
    "paper": AgentConfig(
        actor_bias_eta_scale=1.0,
        actor_output_eta_scale=1.0,
        critic_bias_eta_scale=1.0,
        tau=1.0,
        feedback_weight_scale=1.5,
        input_weight_scale=0.5,
        output_weight_scale=1.0,
        actor_eta=0.003,
        critic_eta=0.3,
        critic_lambda=0.0,
        gamma=0.97,
    ),
}


def preset(name: str, **overrides: Any) -> AgentConfig:
    """The named preset with `overrides` applied, validated."""
    return choose_preset(PRESETS, "agent preset", name, overrides)
