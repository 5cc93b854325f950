"""What every learner with a recurrent actor and the layered critic shares.

`ChaoticActorCritic` (chaos_mj/agent.py) and `NoiseActorCritic` (chaos_mj/baseline.py) differ
in how the actor explores and learns; their arrays' names, read-outs, the critic's value and
the actor's pure dynamics (for Lyapunov measurements) are the same, and live here.

A subclass sets, before using these methods: `config` (with `n_critic_hidden` and
`critic_value_offset`), `n_inputs`, `n_outputs`, `_leak` (1/tau; 1 = no leak), the arrays
named in its class attributes `ARRAYS` and `SCALARS`, and the arrays W_in, b_in, W_fb, W_out,
b_out, u, x, o and critic_W_in, critic_b_in, critic_w_out, critic_b_out.
"""

from __future__ import annotations

import copy as _copy

import numpy as np

from chaos_mj.learners.chaotic import kernels
from chaos_mj.errors import UserError


class RecurrentActorCritic:
    ARRAYS: tuple[str, ...] = ()
    """Names of the learner's arrays (the keys of its state dict)."""
    SCALARS: tuple[str, ...] = ()
    """Names of its cached scalars, kept as 0-d arrays in the state dict."""

    @staticmethod
    def check_sizes(n_inputs, n_outputs, seed) -> None:
        """UserError unless the sizes are positive integers and the seed an integer."""
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise UserError(f"seed must be an integer, got {seed!r}")
        for name, n in (("n_inputs", n_inputs), ("n_outputs", n_outputs)):
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
                raise UserError(f"{name} must be a positive integer, got {n!r}")

    def _as_observation(self, obs) -> np.ndarray:
        s = np.ascontiguousarray(obs, dtype=np.float64)
        if s.shape != (self.n_inputs,):
            raise ValueError(f"observation must have shape ({self.n_inputs},), got {s.shape}")
        return s

    def _kernel_arrays(self) -> tuple[np.ndarray, ...]:
        """The learner's arrays in the order its kernels take them (the order of ARRAYS)."""
        return tuple(getattr(self, name) for name in self.ARRAYS)

    # ------------------------------------------------------------------ episode bookkeeping
    EPISODE_BUFFERS: tuple[str, ...] = ()
    """Arrays zeroed at every episode start (traces, eligibilities, past-step buffers)."""

    def _reset_for_episode(self) -> None:
        """Zero EPISODE_BUFFERS, and the hidden state too if `reset_hidden_each_episode`
        (u = 0 gives x = f(0) = 0; previous outputs 0 too)."""
        for name in self.EPISODE_BUFFERS:
            getattr(self, name).fill(0.0)
        if self.config.reset_hidden_each_episode:
            for name in ("u", "x", "o"):
                getattr(self, name).fill(0.0)

    def _episode_begun(self, value: float, change: float) -> None:
        """Record the first step of an episode: V(obs0) cached, no TD yet."""
        self.value = self.last_value = value
        self.last_output_change = change
        self.last_td = 0.0
        self.in_episode = True

    def _check_in_episode(self) -> None:
        if not self.in_episode:
            raise RuntimeError("observe() called outside an episode: call begin_episode() first")

    def _observed(self, td: float, last: bool, value_next: float, new_value: float,
                  change: float) -> bool:
        """Record one observe step; False if it ended the episode (no action follows)."""
        self.last_td = td
        if last:
            self.last_value = value_next
            self.in_episode = False
            return False
        self.value = self.last_value = new_value
        self.last_output_change = change
        return True

    # ------------------------------------------------------------------ read-outs
    @property
    def hidden(self) -> np.ndarray:
        """Copy of the hidden outputs x_t, in (-0.5, 0.5)."""
        return self.x.copy()

    @property
    def outputs(self) -> np.ndarray:
        """Copy of the latest network outputs o_t."""
        return self.o.copy()

    @property
    def hidden_outputs(self) -> np.ndarray:
        """The hidden outputs x_t, not copied (read only: per-step statistics)."""
        return self.x

    def action_from_state(self, state) -> np.ndarray:
        """The network output o = f(W_out f(u) + b_out) of internal state u (noise excluded)."""
        x = 1.0 / (1.0 + np.exp(-np.asarray(state, dtype=np.float64))) - 0.5
        return 1.0 / (1.0 + np.exp(-(self.W_out @ x + self.b_out))) - 0.5

    def critic_value(self, obs) -> float:
        """V(obs) with the current critic weights (pure)."""
        h = np.empty(self.config.n_critic_hidden)
        return kernels.critic_value(
            self.critic_W_in, self.critic_b_in, self.critic_w_out, self.critic_b_out,
            self.config.critic_value_offset, self._as_observation(obs), h,
        )  # fmt: skip

    # ------------------------------------------------------------------ dynamics (Lyapunov)
    def hidden_state(self) -> np.ndarray:
        """Copy of the actor's internal state u (n_hidden floats): the full state of the
        recurrent dynamics, since x = f(u). Perturb this to measure Lyapunov exponents
        (the paper perturbs "the internal states of hidden neurons")."""
        return self.u.copy()

    def set_hidden_state(self, state) -> None:
        """Set the internal state u (and x = f(u) with it)."""
        u = np.array(state, dtype=np.float64)
        if u.shape != self.u.shape or not np.all(np.isfinite(u)):
            raise ValueError(f"hidden state must be {self.u.shape[0]} finite floats")
        self.u[:] = u
        self.x[:] = kernels.hidden_outputs(u)

    def dynamics_step(self, obs, state) -> tuple[np.ndarray, np.ndarray]:
        """PURE actor step from internal state `state` on input obs: (next state, network
        output). Changes nothing in the agent (no traces, no learning, no noise drawn). From
        state = hidden_state() it gives exactly the state and output that acting on obs gives.
        """
        u = np.ascontiguousarray(state, dtype=np.float64)
        if u.shape != self.u.shape:
            raise ValueError(f"state must have shape {self.u.shape}, got {u.shape}")
        return kernels.actor_dynamics(
            self.W_in, self.b_in, self.W_fb, self.W_out, self.b_out, self._leak,
            self._as_observation(obs), u,
        )  # fmt: skip

    # ------------------------------------------------------------------ saving
    STATE_LABEL = "agent state"
    """How messages about a bad state dict name it."""

    def _shape_hint(self) -> str:
        """What a shape mismatch in a state dict depends on (appended to the message)."""
        return (f"(n_inputs={self.n_inputs}, n_hidden={self.config.n_hidden}, "
                f"n_outputs={self.n_outputs}, n_critic_hidden={self.config.n_critic_hidden})")

    def _state_arrays(self) -> dict[str, np.ndarray]:
        """Copies of every array (C order) and cached scalar (0-d), keyed by name."""
        d = {name: np.array(getattr(self, name), order="C") for name in self.ARRAYS}
        for name in self.SCALARS:
            d[name] = np.array(float(getattr(self, name)))
        return d

    def _checked_state(self, d: dict, extra_keys: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
        """The arrays and scalars of state dict `d` as float arrays, after checking keys
        (`extra_keys` are further keys the subclass reads itself), shapes and finiteness;
        UserError on the first problem, before anything in the agent changes."""
        label = self.STATE_LABEL
        expected = {**self._array_shapes(), **{name: () for name in self.SCALARS}}
        missing = sorted((set(expected) | set(extra_keys)) - set(d))
        unexpected = sorted(set(d) - set(expected) - set(extra_keys))
        if missing or unexpected:
            parts = []
            if missing:
                parts.append(f"missing key(s) {', '.join(missing)}")
            if unexpected:
                parts.append(f"unexpected key(s) {', '.join(map(str, unexpected))}")
            raise UserError(f"{label}: {'; '.join(parts)}")
        arrays = {}
        for name, shape in expected.items():
            try:
                a = np.array(d[name], dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise UserError(f"{label}: {name} is not numeric ({exc})") from None
            if a.shape != shape:
                raise UserError(f"{label}: {name} has shape {a.shape}, expected {shape} "
                                f"{self._shape_hint()}")
            if not np.all(np.isfinite(a)):
                raise UserError(f"{label}: {name} holds non-finite values (NaN or inf)")
            arrays[name] = a
        return arrays

    def _assign_state(self, arrays: dict[str, np.ndarray]) -> None:
        """Copy checked arrays in place (keeping their layout) and set the shared scalars."""
        for name in self.ARRAYS:
            getattr(self, name)[...] = arrays[name]
        self.value = float(arrays["value"])
        self.last_td = float(arrays["last_td"])
        self.last_value = float(arrays["last_value"])
        self.last_output_change = float(arrays["last_output_change"])
        self.in_episode = bool(arrays["in_episode"] != 0.0)

    def copy(self):
        """Independent deep copy (measure on it without touching the learning run)."""
        return _copy.deepcopy(self)

    def weights_finite(self) -> bool:
        """True if every weight, trace, eligibility, state value and cached scalar is finite."""
        return all(np.all(np.isfinite(getattr(self, name))) for name in self.ARRAYS) and all(
            np.isfinite(getattr(self, name)) for name in self.SCALARS
        )
