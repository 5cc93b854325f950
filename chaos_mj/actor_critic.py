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

from chaos_mj import kernels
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

    # ------------------------------------------------------------------ read-outs
    @property
    def hidden(self) -> np.ndarray:
        """Copy of the hidden outputs x_t, in (-0.5, 0.5)."""
        return self.x.copy()

    @property
    def outputs(self) -> np.ndarray:
        """Copy of the latest network outputs o_t."""
        return self.o.copy()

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
    def copy(self):
        """Independent deep copy (measure on it without touching the learning run)."""
        return _copy.deepcopy(self)

    def weights_finite(self) -> bool:
        """True if every weight, trace, eligibility, state value and cached scalar is finite."""
        return all(np.all(np.isfinite(getattr(self, name))) for name in self.ARRAYS) and all(
            np.isfinite(getattr(self, name)) for name in self.SCALARS
        )
