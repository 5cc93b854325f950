"""Every number the learner uses: sizes, weight scales, learning rates, gamma, lambda.

`AgentConfig` is a frozen dataclass; each field carries its documentation as a string literal
right under it (``field_docs()`` reads them back, e.g. for ``--help`` or the README).
The dataclass defaults are the ``"default"`` preset. Build configs with `preset`, or from a
file's mapping with `AgentConfig.from_dict`; both validate, and bad input raises `UserError`.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math
import numbers
import textwrap
from typing import Any

from chaos_mj.errors import UserError


class ConfigFields:
    """Checks, dict conversion and field docs for a frozen dataclass of int, float and bool
    fields, each documented by a string literal right under it. A subclass sets LABEL (how
    messages name it) and calls `check_fields` / `check_ranges` from its `validate`."""

    LABEL = "config"

    @classmethod
    def field_types(cls) -> dict[str, type]:
        """Field name -> python type, read from the annotations (strings under
        `from __future__ import annotations`)."""
        return {f.name: _TYPE_NAMES[f.type if isinstance(f.type, str) else f.type.__name__]
                for f in dataclasses.fields(cls)}

    def check_fields(self) -> None:
        """UserError unless every field has its type, and every float is finite."""
        for name, kind in self.field_types().items():
            value = _check_type(name, getattr(self, name), kind)
            if kind is float and not math.isfinite(value):
                raise UserError(f"{name} must be a finite number, got {value}")

    def check_ranges(self, positive_ints=(), non_negative=(), unit_interval=()) -> None:
        for name in positive_ints:
            if getattr(self, name) < 1:
                raise UserError(f"{name} must be a positive integer, got {getattr(self, name)}")
        for name in non_negative:
            if getattr(self, name) < 0.0:
                raise UserError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in unit_interval:
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise UserError(f"{name} must lie in [0, 1], got {getattr(self, name)}")

    def to_dict(self) -> dict[str, Any]:
        """Plain {field: value} mapping (JSON/TOML friendly)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]):
        """Build and validate a config from a mapping; missing fields keep their defaults.

        Refuses unknown fields (the message lists the valid ones) and ill-typed values:
        an int is fine for a float field; a str is not; a bool is not an int or a float.
        """
        if not isinstance(d, dict):
            raise UserError(f"{cls.LABEL} must be a mapping of fields, got {type(d).__name__}")
        types = cls.field_types()
        unknown = sorted(set(d) - set(types))
        if unknown:
            raise UserError(
                f"unknown {cls.LABEL} field(s): {', '.join(map(str, unknown))}; "
                f"valid fields: {', '.join(types)}"
            )
        values = {name: _check_type(name, v, types[name]) for name, v in d.items()}
        return cls(**values).validate()

    def replace(self, **overrides: Any):
        """A copy with some fields changed (same checks as `from_dict`)."""
        return type(self).from_dict({**self.to_dict(), **overrides})

    @classmethod
    def field_docs(cls) -> dict[str, str]:
        """{field: docstring} read from the string literals under each field."""
        try:
            source = inspect.getsource(cls)
        except (OSError, TypeError):  # no source shipped (e.g. a frozen app)
            return {}
        body = ast.parse(textwrap.dedent(source)).body[0].body
        return {stmt.target.id: " ".join(nxt.value.value.split())
                for stmt, nxt in zip(body, body[1:])
                if isinstance(stmt, ast.AnnAssign) and isinstance(nxt, ast.Expr)
                and isinstance(nxt.value, ast.Constant) and isinstance(nxt.value.value, str)}


_TYPE_NAMES = {"int": int, "float": float, "bool": bool}


@dataclasses.dataclass(frozen=True)
class AgentConfig(ConfigFields):
    """Hyper-parameters of the chaotic actor (ChNN) and its layered critic."""

    LABEL = "agent config"

    # --- actor: chaotic neural network, n_inputs -> n_hidden (recurrent) -> n_outputs ---
    n_hidden: int = 100
    """Hidden (recurrent, chaotic) neurons of the actor. Paper: 100."""

    tau: float = 2.0
    """Time constant of the actor's hidden units, >= 1:
    u_t = (1 - 1/tau) u_{t-1} + (1/tau) (W_in s_t + b_in + W_fb x_{t-1}).
    tau = 1 is the paper's form (no leak). Default 2: best of the feasibility study."""

    feedback_weight_scale: float = 3.0
    """a: recurrent weights W_fb ~ U[-a, a], drawn once, never trained. Chaos sets in near
    a = 1.1 in the paper form. Default 3 (leaky form); paper form 1.5."""

    input_weight_scale: float = 2.0
    """Initial actor input weights W_in ~ U[-w, w] (trained). Default 2 (leaky units need
    larger inputs, else the recurrent drive swamps the sensors); paper form 0.5."""

    output_weight_scale: float = 1.0
    """Initial actor output weights W_out ~ U[-w, w] (trained). 1 in both presets."""

    actor_eta: float = 0.03
    """Actor learning rate: W += actor_eta * TD_t * C_t. Default 0.03 (tuned on the MuJoCo
    task, see README "Learning results"); paper form 0.003."""

    actor_bias_eta_scale: float = 0.0
    """Multiplies actor_eta for the actor's biases (trained as connections from a constant
    input 1, with their own traces). 1 trains them like every other connection; 0 freezes
    them at 0. [choice]: the paper trains only the input->hidden and hidden->output weights.
    Default 0, as the paper: a bias trace sums the output changes (a clean, telescoping
    signal), so trained biases drift and drive the wheels whatever the robot sees; on five
    seeds 0 took 4 of 5 to the target of issue 3, against 3 of 5 at 0.2 (README "Learning
    results"). The paper preset keeps 1."""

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
        self.check_ranges(
            non_negative=("feedback_weight_scale", "input_weight_scale", "output_weight_scale",
                          "critic_input_weight_scale", "critic_output_weight_scale",
                          "actor_eta", "actor_bias_eta_scale", "critic_eta",
                          "critic_bias_eta_scale"),
            unit_interval=("gamma", "critic_lambda"),
        )
        return self


def _check_type(name: str, value: Any, kind: type) -> Any:
    """Return `value` coerced to `kind`, or raise UserError. bool is never a number here."""
    is_bool = isinstance(value, bool) or type(value).__name__ == "bool_"
    if kind is bool:
        if is_bool:
            return bool(value)
    elif kind is int:
        if isinstance(value, numbers.Integral) and not is_bool:
            return int(value)
    elif kind is float:
        if isinstance(value, numbers.Real) and not is_bool:
            return float(value)
    raise UserError(
        f"agent config field {name} must be {kind.__name__}, "
        f"got {type(value).__name__} {value!r}"
    )


def field_docs() -> dict[str, str]:
    """{field: docstring} of AgentConfig (e.g. for ``--help`` or the README)."""
    return AgentConfig.field_docs()


PRESETS: dict[str, AgentConfig] = {
    # Feasibility study's best (METHOD.md sec. 4): leaky tau 2, inputs U[-2,2], a = 3,
    # critic TD(0.9); then tuned on the MuJoCo task: actor eta 0.03 with the actor's biases
    # frozen at 0, critic eta 0.1 with its output bias at 0.1 of it. These are the dataclass
    # defaults.
    "default": AgentConfig(),
    # The paper's form exactly as written: no leak, a = 1.5, one-step backprop critic.
    "paper": AgentConfig(
        actor_bias_eta_scale=1.0,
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
    if name not in PRESETS:
        raise UserError(f"unknown agent preset {name!r}; known presets: {', '.join(PRESETS)}")
    return PRESETS[name].replace(**overrides)
