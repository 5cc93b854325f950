"""NoiseActorCritic, the conventional baseline: gradient, noise, determinism, saving, no chaos."""

import numpy as np
import pytest

from chaos_mj.learners.chaotic.learner import ChaoticActorCritic
from chaos_mj.learners.noise.config import NoiseConfig, field_docs, preset
from chaos_mj.learners.noise.learner import NoiseActorCritic
from chaos_mj.learners.chaotic.config import preset as chaotic_preset
from chaos_mj.errors import UserError
from chaos_mj.analysis.lyapunov import network_exponent, network_one_step_exponent

N_IN, N_OUT = 144, 2


def f(u):
    return 1.0 / (1.0 + np.exp(-u)) - 0.5


def observation_stream(n, seed=123):
    """Sparse inputs in [0, 1], like the visual sensors."""
    rng = np.random.default_rng(seed)
    return (rng.random((n, N_IN)) < 0.1) * rng.random((n, N_IN))


def run_steps(agent, observations, rewards, learn=True):
    actions = [agent.begin_episode(observations[0])]
    for s, r in zip(observations[1:], rewards[1:]):
        actions.append(agent.observe(r, s, 1.0, False, learn=learn))
    return np.array(actions)


def small_agent(**overrides):
    cfg = preset("default", n_hidden=6, n_critic_hidden=3, feedback_weight_scale=0.8,
                 input_weight_scale=1.0, **overrides)
    return NoiseActorCritic(cfg, n_inputs=5, n_outputs=2, seed=4)


# ----------------------------------------------------------------------------- gradient


def window_output(weights, inputs, x_start):
    """o_t by the plain equations from x before the window, over the window's inputs."""
    x = x_start
    for s in inputs:
        x = f(weights["W_in"] @ s + weights["b_in"] + weights["W_fb"] @ x)
    return f(weights["W_out"] @ x + weights["b_out"])


@pytest.mark.parametrize("bptt_steps, n_steps", [(1, 3), (3, 5), (4, 2)])
def test_gradient_matches_finite_differences(bptt_steps, n_steps):
    """exploration_gradient() = d(e . o_t)/dW by central differences, with the gradient cut
    bptt_steps back (or at the episode start when the episode is shorter)."""
    agent = small_agent(bptt_steps=bptt_steps)
    rng = np.random.default_rng(0)
    agent.set_hidden_state(rng.normal(0, 1, 6))  # a non-zero state before the episode
    observations = rng.random((n_steps, 5))
    hidden_before = [agent.hidden]
    run_steps(agent, observations, np.zeros(n_steps), learn=False)
    # x after each step by the plain equations: x before the window is among them.
    state = agent.state_dict()
    weights = {k: state[k] for k in ("W_in", "b_in", "W_fb", "W_out", "b_out")}
    xs = [hidden_before[0]]
    for s in observations:
        xs.append(f(weights["W_in"] @ s + weights["b_in"] + weights["W_fb"] @ xs[-1]))
    np.testing.assert_allclose(agent.hidden, xs[-1], rtol=1e-12)
    window = min(bptt_steps, n_steps)
    inputs, x_start = observations[n_steps - window:], xs[n_steps - window]
    e = agent.exploration
    assert np.all(e != 0.0)

    def objective(w):
        return e @ window_output(w, inputs, x_start)

    grads = agent.exploration_gradient()
    eps = 1e-6
    for name, grad in grads.items():
        numeric = np.zeros_like(grad)
        for index in np.ndindex(grad.shape):
            plus = {k: v.copy() for k, v in weights.items()}
            minus = {k: v.copy() for k, v in weights.items()}
            plus[name][index] += eps
            minus[name][index] -= eps
            numeric[index] = (objective(plus) - objective(minus)) / (2 * eps)
        np.testing.assert_allclose(grad, numeric, rtol=1e-6, atol=1e-10, err_msg=name)


def test_actor_update_is_eta_td_times_gradient():
    agent = small_agent(bptt_steps=2, actor_eta=0.7)
    observations = np.random.default_rng(1).random((4, 5))
    run_steps(agent, observations[:3], np.zeros(3), learn=False)
    grads, before = agent.exploration_gradient(), agent.state_dict()
    agent.observe(0.3, observations[3], 1.0, False, learn=True)
    after = agent.state_dict()
    td = agent.last_td
    assert td != 0.0
    for name in ("W_in", "b_in", "W_out", "b_out"):
        np.testing.assert_allclose(after[name] - before[name], 0.7 * td * grads[name],
                                   rtol=1e-9, atol=1e-15, err_msg=name)
    np.testing.assert_array_equal(after["W_fb"], before["W_fb"])  # not trained by default


def test_train_feedback_moves_the_feedback_weights():
    agent = small_agent(bptt_steps=2, train_feedback=True)
    observations = np.random.default_rng(1).random((4, 5))
    run_steps(agent, observations[:3], np.zeros(3), learn=False)
    grads, before = agent.exploration_gradient(), agent.state_dict()["W_fb"]
    agent.observe(0.3, observations[3], 1.0, False)
    np.testing.assert_allclose(agent.state_dict()["W_fb"] - before,
                               agent.config.actor_eta * agent.last_td * grads["W_fb"], rtol=1e-9)


# ----------------------------------------------------------------------------- noise


def test_noise_changes_the_action_and_sigma_zero_removes_it():
    s = observation_stream(1)[0]
    noisy = NoiseActorCritic(preset("default"), N_IN, N_OUT, seed=0)
    action = noisy.begin_episode(s)
    assert not np.allclose(action, noisy.outputs)
    np.testing.assert_array_equal(action, np.clip(noisy.outputs + noisy.exploration, -0.5, 0.5))
    np.testing.assert_array_equal(noisy.last_action, action)
    quiet = NoiseActorCritic(preset("default", noise_sigma=0.0), N_IN, N_OUT, seed=0)
    np.testing.assert_array_equal(quiet.begin_episode(s), quiet.outputs)
    np.testing.assert_array_equal(quiet.outputs, noisy.outputs)  # same weights, same o


def test_clipped_action_keeps_the_whole_noise_as_the_error():
    agent = NoiseActorCritic(preset("default", noise_sigma=2.0), N_IN, N_OUT, seed=0)
    action = agent.begin_episode(observation_stream(1)[0])
    assert np.any(np.abs(agent.outputs + agent.exploration) > 0.5)
    assert np.all(np.abs(action) <= 0.5)
    np.testing.assert_array_equal(action, np.clip(agent.outputs + agent.exploration, -0.5, 0.5))


def test_noise_has_the_configured_size():
    # Tiny output weights keep o near 0, so the noise is never clipped.
    cfg = preset("default", noise_sigma=0.05, output_weight_scale=0.01)
    agent = NoiseActorCritic(cfg, N_IN, N_OUT, seed=0)
    run_steps(agent, observation_stream(2000), np.zeros(2000), learn=False)
    explorations = []
    for s in observation_stream(2000, seed=9):
        agent.observe(0.0, s, 1.0, False, learn=False)
        explorations.append(agent.exploration.copy())
    assert np.std(explorations) == pytest.approx(0.05, rel=0.05)


def test_same_seed_same_run_different_seed_differs():
    obs, rewards = observation_stream(300), np.random.default_rng(2).normal(0, 0.1, 300)
    runs = [run_steps(NoiseActorCritic(preset("default"), N_IN, N_OUT, seed=s), obs, rewards)
            for s in (7, 7, 8)]
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.allclose(runs[0], runs[2])


def test_same_initial_weights_as_the_chaotic_learner_for_a_seed():
    noise = NoiseActorCritic(preset("default"), N_IN, N_OUT, seed=3).state_dict()
    chaotic = ChaoticActorCritic(chaotic_preset("default"), N_IN, N_OUT, seed=3).state_dict()
    for name in ("W_out", "critic_W_in", "critic_w_out"):
        np.testing.assert_array_equal(noise[name], chaotic[name])
    np.testing.assert_allclose(noise["W_fb"], chaotic["W_fb"] * 0.5 / 3.0, rtol=1e-12)


# ----------------------------------------------------------------------------- saving


@pytest.mark.parametrize("name", ["default", "bptt"])
def test_state_dict_round_trip_continues_bit_identically(name, tmp_path):
    obs, rewards = observation_stream(400), np.random.default_rng(3).normal(0, 0.1, 400)
    a = NoiseActorCritic(preset(name), N_IN, N_OUT, seed=1)
    run_steps(a, obs[:200], rewards[:200])
    np.savez(tmp_path / "state.npz", **a.state_dict())  # as the checkpoints store it
    with np.load(tmp_path / "state.npz", allow_pickle=False) as data:
        saved = {k: data[k] for k in data.files}
    b = NoiseActorCritic(preset(name), N_IN, N_OUT, seed=99)
    b.load_state_dict(saved)
    c = a.copy()
    for s, r in zip(obs[200:], rewards[200:]):
        actions = [agent.observe(r, s, 1.0, False) for agent in (a, b, c)]
        np.testing.assert_array_equal(actions[0], actions[1])
        np.testing.assert_array_equal(actions[0], actions[2])
    for key, value in a.state_dict().items():
        np.testing.assert_array_equal(value, b.state_dict()[key], err_msg=key)


def test_load_state_dict_rejects_bad_input_and_changes_nothing():
    agent = NoiseActorCritic(preset("default"), N_IN, N_OUT, seed=1)
    good = agent.state_dict()
    for corrupt, message in (
        (lambda d: d.pop("W_in"), "missing"),
        (lambda d: d.update(extra=np.zeros(1)), "unexpected"),
        (lambda d: d.update(W_out=np.zeros((3, 100))), "shape"),
        (lambda d: d.update(b_in=np.full(100, np.nan)), "non-finite"),
        (lambda d: d.update(noise_rng_state=np.zeros(3)), "uint64"),
        (lambda d: d.update(n_past=np.array(5.0)), "n_past"),
    ):
        bad = agent.state_dict()
        corrupt(bad)
        with pytest.raises(UserError, match=message):
            agent.load_state_dict(bad)
    for key, value in agent.state_dict().items():
        np.testing.assert_array_equal(value, good[key])


def test_weights_finite_and_terminal_step():
    agent = NoiseActorCritic(preset("default"), N_IN, N_OUT, seed=1)
    s = observation_stream(1)[0]
    agent.begin_episode(s)
    v0 = agent.last_value
    assert agent.observe(1.0, s, 0.0, True, learn=False) is None
    assert agent.last_td == pytest.approx(1.0 - v0, abs=1e-14)
    assert agent.weights_finite()
    agent.W_in[0, 0] = np.inf
    assert not agent.weights_finite()
    with pytest.raises(RuntimeError, match="begin_episode"):
        agent.observe(0.0, s, 1.0, False)


# ----------------------------------------------------------------------------- dynamics


def test_dynamics_step_is_pure_and_matches_acting():
    agent = NoiseActorCritic(preset("default"), N_IN, N_OUT, seed=2)
    obs = observation_stream(3)
    agent.begin_episode(obs[0])
    state_before, saved = agent.hidden_state(), agent.state_dict()
    u_next, o_next = agent.dynamics_step(obs[1], state_before)
    for key, value in agent.state_dict().items():
        np.testing.assert_array_equal(value, saved[key])
    agent.observe(0.0, obs[1], 1.0, False, learn=False)
    np.testing.assert_array_equal(u_next, agent.hidden_state())
    np.testing.assert_array_equal(o_next, agent.outputs)


def test_actor_dynamics_are_not_chaotic():
    obs = observation_stream(8, seed=5)
    noise = NoiseActorCritic(preset("default"), N_IN, N_OUT, seed=0)
    chaotic = ChaoticActorCritic(chaotic_preset("default"), N_IN, N_OUT, seed=0)
    for s in (obs[0], np.zeros(N_IN)):
        assert network_exponent(noise, s, n_steps=500, n_transient=100) < -0.1
    assert network_exponent(chaotic, obs[0], n_steps=500, n_transient=100) > 0.0
    # The paper's one-step measure over several cases, from states on the trajectory.
    states = []
    noise.begin_episode(obs[0])
    for s in obs:
        noise.observe(0.0, s, 1.0, False, learn=False)
        states.append(noise.hidden_state())
    rng = np.random.default_rng(0)
    assert network_one_step_exponent(noise, obs, rng, states=np.array(states)) < 0.0


# ----------------------------------------------------------------------------- config


def test_config_round_trip_and_validation():
    cfg = preset("bptt", noise_sigma=0.1)
    assert NoiseConfig.from_dict(cfg.to_dict()) == cfg
    assert cfg.bptt_steps == 10 and preset("default").bptt_steps == 1
    for bad, message in (({"noise_sigma": -0.1}, "noise_sigma"), ({"bptt_steps": 0}, "bptt_steps"),
                         ({"gamma": 1.5}, "gamma"), ({"actor_eta": "1"}, "actor_eta"),
                         ({"train_feedback": 1}, "train_feedback"), ({"tau": 2.0}, "unknown")):
        with pytest.raises(UserError, match=message):
            NoiseConfig.from_dict(bad)
    with pytest.raises(UserError, match="preset"):
        preset("nope")
    docs = field_docs()
    assert set(docs) == set(cfg.to_dict()) and all(docs.values())


def test_registered_as_agent_noise():
    from chaos_mj import learners

    spec = learners.learner_spec("noise")
    assert spec.learner_class is NoiseActorCritic
    assert spec.make_config("default", {"noise_sigma": 0.1}).noise_sigma == 0.1
