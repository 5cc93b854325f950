"""Lyapunov exponents of any map ``state -> next state`` (numpy arrays), plus the actor's.

Two estimators:

* `one_step_exponent` -- the paper's Fig. 6(d) measure: add a perturbation of size
  d_before to each of several states, run one step, and average ln(d_after / d_before).
  It is a local expansion rate, not an asymptotic exponent.
* `benettin_exponent` -- the largest Lyapunov exponent by the renormalised
  two-trajectory method (Benettin et al. 1980): follow x and a copy at distance d0, and
  after every `renorm_every` steps log the growth of their distance and pull the copy back
  to distance d0 along the current separation.

Neither function draws random numbers unless the caller passes a seeded generator.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

StepFn = Callable[[np.ndarray], np.ndarray]


def one_step_exponent(
    step_fn: StepFn,
    states,
    rng_or_directions: np.random.Generator | np.ndarray,
    d_before: float = 1e-6,
) -> float:
    """mean over states x of ln(|F(x + d) - F(x)| / |d|), |d| = d_before.

    states: (n_states, dim) array (or a sequence of dim-vectors).
    rng_or_directions: a seeded `np.random.Generator` (a random direction per state, drawn
        from a normal distribution, i.e. uniform on the sphere), or explicit directions of
        shape (dim,) (the same for every state) or (n_states, dim); they are rescaled to
        norm d_before.
    """
    states = np.atleast_2d(np.asarray(states, dtype=np.float64))
    directions = _directions(rng_or_directions, states.shape)
    d = directions * (d_before / np.linalg.norm(directions, axis=1, keepdims=True))
    logs = [
        np.log(np.linalg.norm(_step(step_fn, x + dx) - _step(step_fn, x)) / d_before)
        for x, dx in zip(states, d)
    ]
    return float(np.mean(logs))


def benettin_exponent(
    step_fn: StepFn,
    x0,
    n_steps: int,
    d0: float = 1e-8,
    renorm_every: int = 1,
    n_transient: int = 100,
    direction=None,
) -> float:
    """Largest Lyapunov exponent of x_{t+1} = F(x_t): (1/n_steps) sum ln(d_k / d0).

    x0: start; the first n_transient steps are run but not measured (to reach the attractor).
    direction: first perturbation direction (default: all ones, normalised: deterministic).
    A renormalisation every `renorm_every` steps (and at the end) keeps the separation small.
    Returns -inf if the two trajectories merge exactly (a superstable orbit).
    """
    if n_steps < 1 or renorm_every < 1 or n_transient < 0 or not d0 > 0:
        raise ValueError("need n_steps >= 1, renorm_every >= 1, n_transient >= 0 and d0 > 0")
    x = np.array(x0, dtype=np.float64).reshape(-1)
    for _ in range(n_transient):
        x = _step(step_fn, x)
    u = np.ones_like(x) if direction is None else np.asarray(direction, dtype=np.float64)
    y = x + u.reshape(x.shape) * (d0 / np.linalg.norm(u))
    total_log_growth = 0.0
    for t in range(1, n_steps + 1):
        x = _step(step_fn, x)
        y = _step(step_fn, y)
        if t % renorm_every == 0 or t == n_steps:
            separation = y - x
            d = np.linalg.norm(separation)
            if d == 0.0:
                return -np.inf
            total_log_growth += np.log(d / d0)
            y = x + separation * (d0 / d)
    return float(total_log_growth / n_steps)


def network_exponent(
    agent,
    obs,
    n_steps: int = 2000,
    n_transient: int = 300,
    d0: float = 1e-8,
    state0=None,
    kick: float = 0.1,
) -> float:
    """Largest Lyapunov exponent of the actor's autonomous hidden dynamics under a fixed
    observation: Benettin over the pure map u -> agent.dynamics_step(obs, u)[0].

    The agent is not changed. The start is `state0` (default: agent.hidden_state()) moved
    by `kick` along the normalised all-ones vector: with a zero observation and zero biases,
    u = 0 is an exact (unstable) fixed point, and a fresh agent sits on it; the kick puts the
    trajectory on the attractor instead (pass kick=0 to measure from state0 exactly).
    """
    obs = np.asarray(obs, dtype=np.float64)
    start = agent.hidden_state() if state0 is None else np.array(state0, dtype=np.float64)
    start = start + kick / np.sqrt(start.size)

    def step(u):
        return agent.dynamics_step(obs, u)[0]

    return benettin_exponent(step, start, n_steps, d0=d0, n_transient=n_transient)


def _step(step_fn: StepFn, x: np.ndarray) -> np.ndarray:
    return np.asarray(step_fn(x), dtype=np.float64).reshape(x.shape)


def _directions(rng_or_directions, shape: tuple[int, int]) -> np.ndarray:
    if isinstance(rng_or_directions, np.random.Generator):
        return rng_or_directions.standard_normal(shape)
    directions = np.asarray(rng_or_directions, dtype=np.float64)
    if directions.shape == shape[1:]:
        directions = np.broadcast_to(directions, shape)
    if directions.shape != shape:
        raise ValueError(f"directions must have shape {shape[1:]} or {shape}")
    if np.any(np.linalg.norm(directions, axis=1) == 0.0):
        raise ValueError("a perturbation direction is zero")
    return directions


def internal_directions(agent, rng: np.random.Generator, n: int) -> np.ndarray:
    """n random perturbation directions of the agent's dynamics state that move only the
    hidden neurons' internal states u, its first `hidden_outputs.size` entries (the paper
    perturbs "the internal states of hidden neurons"); the rest of the state, such as a
    refractory record, starts unperturbed. Normal draws: uniform on the sphere of u."""
    n_state, n_units = agent.hidden_state().size, agent.hidden_outputs.size
    directions = np.zeros((n, n_state))
    directions[:, :n_units] = rng.standard_normal((n, n_units))
    return directions


def network_one_step_exponent(
    agent,
    observations,
    rng_or_directions: np.random.Generator | np.ndarray,
    d_before: float = 1e-6,
    states=None,
) -> float:
    """The paper's Fig. 6(d) measure for the actor: mean over cases c of
    ln(|u'(u_c + d) - u'(u_c)| / d_before), one step of agent.dynamics_step on observation c.

    observations: (n_cases, n_inputs); states: (n_cases, state size) dynamics states
    (default: the agent's current hidden state for every case). A generator draws
    `internal_directions` (u only). The agent is not changed.
    """
    observations = np.atleast_2d(np.asarray(observations, dtype=np.float64))
    n_cases = observations.shape[0]
    if states is None:
        states = np.tile(agent.hidden_state(), (n_cases, 1))
    states = np.atleast_2d(np.asarray(states, dtype=np.float64))
    if states.shape[0] != n_cases:
        raise ValueError("need one state per observation")
    if isinstance(rng_or_directions, np.random.Generator):
        directions = internal_directions(agent, rng_or_directions, n_cases)
    else:
        directions = _directions(rng_or_directions, states.shape)
    logs = [
        one_step_exponent(lambda u, s=s: agent.dynamics_step(s, u)[0], u[None], d[None], d_before)
        for s, u, d in zip(observations, states, directions)
    ]
    return float(np.mean(logs))
