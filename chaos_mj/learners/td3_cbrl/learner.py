"""TD3-CBRL (Matsuki, Sakemi & Aihara 2024): a fixed chaotic echo-state reservoir explores, a
readout trained by TD3 acts on its state, and acting adds no noise.

The equations are `chaos_mj.learners.td3_cbrl.reference` (plain numpy, the specification),
in short::

    reservoir  x_t = (1 - a) x_{t-1} + a tanh(W_rec x_{t-1} + W_in s_t + b)   (fixed)
    action     a_t = the bounds' range of mu(x_t),  mu = tanh(MLP(x)) in [-1, 1]
    critics    Q_1, Q_2 (s, mu) MLPs, target copies, clipped double-Q target with
               target-policy smoothing, actor and targets every policy_delay updates

The reservoir steps in numpy (float64) on every observation, the last of an episode too, so
its state runs on; the networks and their updates run on JAX + optax (`networks`, float32),
one minibatch update per stored transition once `warmup_steps` are stored.

Randomness: the reservoir and the initial networks are drawn from
``np.random.default_rng(seed)``, then dropped. Learning draws from the learner's own
generator (seeded from ``SeedSequence(seed).spawn(1)``, its state in `state_dict()`): the
minibatch indices and the smoothing noise. Acting, `dynamics_step` and `action_from_state`
draw nothing: exploration is the reservoir's own chaos.

The state dict holds the reservoir, the six networks, both Adam states, the replay buffer's
filled rows (float32), the generator and the counters: a resumed run continues bit for bit.
"""

from __future__ import annotations

import copy as _copy
import functools

import jax
import jax.numpy as jnp
import numpy as np
from threadpoolctl import ThreadpoolController

from chaos_mj.learners.noise.learner import decode_rng_state, encode_rng_state
from chaos_mj.learners.recurrent import checked_action_bounds, checked_arrays, read_only
from chaos_mj.learners.td3_cbrl.config import TD3CBRLConfig
from chaos_mj.learners.td3_cbrl.networks import NETS, Networks
from chaos_mj.learners.td3_cbrl.replay import PREFIX, ReplayBuffer

RNG_KEY = "rng_state"
"""State-dict key of the learning generator's state (PCG64 as uint64[6])."""
OPTIMISERS = ("actor_opt", "critic_opt")
SCALARS = ("last_td", "last_output_change", "in_episode", "env_steps", "updates")
LABEL = "td3_cbrl agent state"
HOST_NETS = ("actor", "critic1", "actor_target", "critic1_target", "critic2_target")
"""The networks acting and the TD error read, kept as numpy copies (`TD3CBRL._refresh`)."""


@functools.lru_cache(maxsize=1)
def numpy_blas():
    """numpy's BLAS library as threadpoolctl controls it (looked up once, on first use)."""
    return ThreadpoolController().select(user_api="blas")


def one_blas_thread(method):
    """Run `method` with numpy's BLAS on one thread. OpenBLAS splits a matrix-vector product
    over its threads (one per core by default), the split changes the last bits of the
    reservoir's and the readout's products, and the chaos takes two such runs apart within
    an episode; on one thread a seed gives the same run whatever the machine's core count.
    The limit is set and restored around each call (about 10 us), not for the process."""
    @functools.wraps(method)
    def wrapped(*args, **kwargs):
        with numpy_blas().limit(limits=1):
            return method(*args, **kwargs)

    return wrapped


@functools.lru_cache(maxsize=8)
def networks_for(config: TD3CBRLConfig, n_inputs: int, n_outputs: int) -> Networks:
    """One `Networks` (and its compiled steps) per config and size, shared by copies."""
    return Networks(config, n_inputs, n_outputs)


def draw_reservoir(rng: np.random.Generator, config: TD3CBRLConfig, n_inputs: int) -> dict:
    """W_rec ~ N(0, 1) scaled to spectral radius rho, W_in ~ U[-w, w], b ~ U[-w_b, w_b]."""
    n = config.n_reservoir
    W_rec = rng.standard_normal((n, n))
    radius = float(np.max(np.abs(np.linalg.eigvals(W_rec))))
    W_rec *= config.spectral_radius / radius
    W_in = rng.uniform(-config.input_scale, config.input_scale, (n, n_inputs))
    b = rng.uniform(-config.bias_scale, config.bias_scale, n)
    return {"W_rec": W_rec, "W_in": W_in, "b": b}


class TD3CBRL:
    """Reservoir n_inputs -> n_reservoir (fixed, chaotic), readout -> n_outputs, twin critics.

    Read-outs: `last_td` (TD error of the latest transition, before the update, no smoothing
    noise), `last_output_change` (mean |a_t - a_{t-1}|), `hidden` / `hidden_outputs` (the
    reservoir state x, in (-1, 1)), `outputs` (mu(x_t)), `last_action`, `in_episode`,
    `env_steps` (transitions stored), `updates` (critic updates done).
    """

    @one_blas_thread
    def __init__(self, config: TD3CBRLConfig, n_inputs: int, n_outputs: int, seed: int,
                 action_bounds=None):
        """`action_bounds`: (low, high), finite numbers or one per output; default (-0.5, 0.5)."""
        self.config, self.n_inputs, self.n_outputs = config, int(n_inputs), int(n_outputs)
        self.action_low, self.action_high = checked_action_bounds(action_bounds, self.n_outputs,
                                                                  finite=True)
        rng = np.random.default_rng(seed)  # local: weights only
        self.reservoir = draw_reservoir(rng, config, self.n_inputs)
        self._networks = networks_for(config, self.n_inputs, self.n_outputs)
        self.nets = self._networks.init(rng)
        self.actor_opt, self.critic_opt = self._networks.init_optimisers(self.nets)
        self._rng = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(1)[0])
        self.buffer = ReplayBuffer(config.buffer_size, self.n_inputs, config.n_reservoir,
                                   self.n_outputs)
        self.x = np.zeros(config.n_reservoir)
        self.obs = np.zeros(self.n_inputs)
        self.m = np.zeros(self.n_outputs)
        self.last_td = self.last_output_change = 0.0
        self.in_episode = False
        self.env_steps = self.updates = 0
        self._host = {}
        self._refresh(*HOST_NETS)

    # ------------------------------------------------------------------ pure pieces
    def _next_state(self, x, s) -> np.ndarray:
        """x_t = (1 - a) x_{t-1} + a tanh(W_rec x_{t-1} + W_in s_t + b)."""
        r, a = self.reservoir, self.config.leak_rate
        return (1.0 - a) * x + a * np.tanh(r["W_rec"] @ x + r["W_in"] @ s + r["b"])

    def _refresh(self, *names: str) -> None:
        """float64 numpy copies of these networks' layers: acting and the per-step TD error
        run on them in numpy, without a JAX call."""
        for name in names:
            self._host[name] = [(np.asarray(W, np.float64), np.asarray(b, np.float64))
                                for W, b in self.nets[name]]

    def _mlp(self, name: str, z) -> np.ndarray:
        """Network `name` on one input: ReLU between the layers, none after the last."""
        layers = self._host[name]
        for k, (W, b) in enumerate(layers):
            z = W @ z + b
            if k < len(layers) - 1:
                z = np.maximum(z, 0.0)
        return z

    def _readout(self, x, name: str = "actor") -> np.ndarray:
        """mu(x) = tanh(W_L ... relu(W_0 x + b_0) ... + b_L), in [-1, 1]."""
        return np.tanh(self._mlp(name, x))

    def _td_error(self, row: dict) -> float:
        """TD of one transition at the current networks, no smoothing noise:
        r + gamma d min_i Q'_i(s', mu'(x')) - Q_1(s, m)."""
        after = np.concatenate([row["next_obs"], self._readout(row["next_x"], "actor_target")])
        q_next = min(self._mlp("critic1_target", after)[0], self._mlp("critic2_target", after)[0])
        q = self._mlp("critic1", np.concatenate([row["obs"], row["m"]]))[0]
        return float(row["reward"] + self.config.gamma * row["discount"] * q_next - q)

    def _emit(self, m) -> np.ndarray:
        """The action of readout output m: low + (m + 1) (high - low) / 2."""
        return self.action_low + (m + 1.0) * (self.action_high - self.action_low) / 2.0

    def _as_vector(self, value, size: int, what: str) -> np.ndarray:
        v = np.ascontiguousarray(value, dtype=np.float64)
        if v.shape != (size,):
            raise ValueError(f"{what} must have shape ({size},), got {v.shape}")
        return v

    # ------------------------------------------------------------------ acting and learning
    def _act(self, x) -> np.ndarray:
        """Take reservoir state x as the current one and return its action (no noise)."""
        previous = self._emit(self.m)
        self.x, self.m = x, self._readout(x)
        action = self._emit(self.m)
        self.last_output_change = float(np.mean(np.abs(action - previous)))
        return action

    @one_blas_thread
    def begin_episode(self, obs) -> np.ndarray:
        """Start an episode on obs0 (x = 0 first if reset_reservoir_each_episode): the
        reservoir steps on it; returns the action of its state."""
        s = self._as_vector(obs, self.n_inputs, "observation")
        x = np.zeros_like(self.x) if self.config.reset_reservoir_each_episode else self.x
        self.obs, self.in_episode, self.last_td = s, True, 0.0
        self.buffer.forget_current()
        return self._act(self._next_state(x, s))

    @one_blas_thread
    def observe(self, reward: float, obs, discount: float, last: bool, learn: bool = True):
        """The answer to the last action: the reservoir steps on obs; TD of the transition;
        if learn, store it and update (TD3, after warm-up); the next action unless last."""
        if not self.in_episode:
            raise RuntimeError("observe() called outside an episode: call begin_episode() first")
        s_next = self._as_vector(obs, self.n_inputs, "observation")
        x_next = self._next_state(self.x, s_next)
        row = {"obs": self.obs, "x": self.x, "m": self.m, "reward": float(reward),
               "discount": float(discount), "next_obs": s_next, "next_x": x_next}
        self.last_td = self._td_error(row)
        if learn:
            self.buffer.add(**row)
            self.env_steps += 1
            self._learn()
        else:
            self.buffer.forget_current()
        self.obs = s_next
        if last:
            self.x, self.in_episode = x_next, False
            return None
        return self._act(x_next)

    def _learn(self) -> None:
        """updates_per_step TD3 updates once warmup_steps transitions are stored."""
        cfg = self.config
        if len(self.buffer) < max(cfg.warmup_steps, 1):
            return
        for _ in range(cfg.updates_per_step):
            batch = self.buffer.sample(self._rng, cfg.batch_size)
            eps = self._rng.normal(0.0, cfg.policy_noise, (cfg.batch_size, self.n_outputs))
            batch = {k: jnp.asarray(v) for k, v in batch.items()}
            self.nets, self.critic_opt, _ = self._networks.critic_step(
                self.nets, self.critic_opt, batch, jnp.asarray(eps, jnp.float32))
            self.updates += 1
            if self.updates % cfg.policy_delay == 0:
                self.nets, self.actor_opt = self._networks.actor_step(self.nets, self.actor_opt,
                                                                      batch)
                self._refresh(*HOST_NETS)
            else:
                self._refresh("critic1")

    # ------------------------------------------------------------------ read-outs
    @property
    def hidden(self) -> np.ndarray:
        return self.x.copy()

    @property
    def hidden_outputs(self) -> np.ndarray:
        """The reservoir state x, a read-only view (it lies in (-1, 1)): the saturation
        statistic counts |x| > 0.45 of it."""
        return read_only(self.x)

    @property
    def outputs(self) -> np.ndarray:
        """Copy of the readout's latest output mu(x_t), in [-1, 1]."""
        return self.m.copy()

    @property
    def last_action(self) -> np.ndarray:
        """The latest action (noise-free, as every action of this learner)."""
        return self._emit(self.m)

    # ------------------------------------------------------------------ dynamics (ChaosProbe)
    def hidden_state(self) -> np.ndarray:
        """Copy of the reservoir state x: the full state of the dynamics."""
        return self.x.copy()

    def set_hidden_state(self, state) -> None:
        x = np.array(state, dtype=np.float64)
        if x.shape != self.x.shape or not np.all(np.isfinite(x)):
            raise ValueError(f"hidden state must be {self.x.shape[0]} finite floats")
        self.x = x

    @one_blas_thread
    def dynamics_step(self, obs, state) -> tuple[np.ndarray, np.ndarray]:
        """PURE: (next reservoir state on obs, its action). Changes nothing, draws nothing."""
        x = self._next_state(self._as_vector(state, self.x.shape[0], "state"),
                             self._as_vector(obs, self.n_inputs, "observation"))
        return x, self._emit(self._readout(x))

    @one_blas_thread
    def action_from_state(self, state) -> np.ndarray:
        """PURE: the action of reservoir state x, the bounds' range of mu(x)."""
        return self._emit(self._readout(self._as_vector(state, self.x.shape[0], "state")))

    # ------------------------------------------------------------------ saving
    def _fixed_state(self) -> dict[str, np.ndarray]:
        """Everything but the buffer and the generator, as numpy copies."""
        d = {name: value.copy() for name, value in self.reservoir.items()}
        d.update(x=self.x.copy(), obs=self.obs.copy(), m=self.m.copy())
        for name in SCALARS:
            d[name] = np.array(float(getattr(self, name)))
        for net in NETS:
            for k, (W, b) in enumerate(self.nets[net]):
                d[f"{net}.W{k}"], d[f"{net}.b{k}"] = np.array(W), np.array(b)
        for name in OPTIMISERS:
            for k, leaf in enumerate(jax.tree_util.tree_leaves(getattr(self, name))):
                d[f"{name}.{k}"] = np.array(leaf)
        return d

    def state_dict(self) -> dict[str, np.ndarray]:
        """Copies of everything that changes (buffer rows float32); loading resumes bit for bit."""
        d = self._fixed_state()
        d.update(self.buffer.state_dict())
        d[RNG_KEY] = encode_rng_state(self._rng.bit_generator.state)
        return d

    def load_state_dict(self, d: dict) -> None:
        """Restore a `state_dict()`; everything is checked first (UserError, nothing changed)."""
        template = self._fixed_state()
        values = checked_arrays(
            d, {name: (like.shape, like.dtype) for name, like in template.items()},
            (*self.buffer.keys(), RNG_KEY), LABEL,
            "(check n_reservoir, actor_hidden, critic_hidden and the task)")
        rows = self.buffer.checked(d)
        rng_state = decode_rng_state(d[RNG_KEY])
        # --- checked: assign
        self.reservoir = {name: values[name].copy() for name in self.reservoir}
        self.x, self.obs, self.m = (values[name].copy() for name in ("x", "obs", "m"))
        self.last_td, self.last_output_change = float(values["last_td"]), float(values["last_output_change"])
        self.in_episode = bool(values["in_episode"] != 0.0)
        self.env_steps, self.updates = int(values["env_steps"]), int(values["updates"])
        self.nets = {net: [(jnp.asarray(values[f"{net}.W{k}"]), jnp.asarray(values[f"{net}.b{k}"]))
                           for k in range(len(self.nets[net]))] for net in NETS}
        for name in OPTIMISERS:
            leaves, tree = jax.tree_util.tree_flatten(getattr(self, name))
            setattr(self, name, jax.tree_util.tree_unflatten(
                tree, [jnp.asarray(values[f"{name}.{k}"]) for k in range(len(leaves))]))
        self.buffer.assign(rows)
        self._rng.bit_generator.state = rng_state
        self._refresh(*HOST_NETS)

    def weights_finite(self) -> bool:
        """True if the reservoir state and every network weight are finite."""
        return bool(np.all(np.isfinite(self.x)) and all(
            bool(jnp.all(jnp.isfinite(leaf))) for leaf in jax.tree_util.tree_leaves(self.nets)))

    def copy(self) -> "TD3CBRL":
        """An independent copy (the networks are immutable JAX arrays, shared until updated;
        the compiled steps are shared)."""
        twin = _copy.copy(self)
        twin.reservoir = {name: value.copy() for name, value in self.reservoir.items()}
        twin.x, twin.obs, twin.m = self.x.copy(), self.obs.copy(), self.m.copy()
        twin.buffer = _copy.deepcopy(self.buffer)
        twin._rng = _copy.deepcopy(self._rng)
        twin._host = dict(self._host)  # replaced, never changed in place
        return twin
