"""TD3-CBRL (`--agent td3_cbrl`): the reservoir against its stated equations, shapes,
determinism, resume identity, no random draws in acting, the Lyapunov probe, a short
learning test, and every command a learner runs in, on tiny runs."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from dm_env import specs

pytest.importorskip("jax")  # the td3 extra (the test extra installs it)

from chaos_mj.analysis.lyapunov import network_exponent, network_one_step_exponent  # noqa: E402
from chaos_mj.cli import main  # noqa: E402
from chaos_mj.errors import UserError  # noqa: E402
from chaos_mj.learners import LEARNERS, ChaosProbe, Learner, build_learner  # noqa: E402
from chaos_mj.learners.td3_cbrl import reference  # noqa: E402
from chaos_mj.training import checkpoints  # noqa: E402

SPEC = LEARNERS["td3_cbrl"]
N_IN, N_OUT = 6, 2
SMALL = {"n_reservoir": 24, "actor_hidden": 16, "critic_hidden": 16, "batch_size": 8,
         "warmup_steps": 20}
"""A config small enough to compile and step in a blink; the equations are the same."""
TINY_TASK = ["--task-option", "time_limit_steps=40"]
TINY_AGENT = ["--set", "warmup_steps=30", "--set", "n_reservoir=32", "--set", "batch_size=16"]


def make(seed=0, **changes):
    return SPEC.learner_class(SPEC.make_config("default", {**SMALL, **changes}), N_IN, N_OUT,
                              seed)


def observations(n, seed=5):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, (n, N_IN))


def run(agent, obs, learn=True, reward=0.1):
    actions = [agent.begin_episode(obs[0])]
    for s in obs[1:]:
        actions.append(agent.observe(reward, s, 1.0, False, learn=learn))
    return np.array(actions)


def assert_same_state(a: dict, b: dict):
    assert set(a) == set(b)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


# ----------------------------------------------------------------------------- the learner


def test_it_follows_both_protocols_and_is_sized_from_the_task_specs():
    observation_spec = {"cells": specs.Array((2, 3), np.float64)}
    action_spec = specs.BoundedArray((N_OUT,), np.float64, minimum=[-1.0, 0.0], maximum=1.0)
    agent = build_learner("td3_cbrl", SPEC.make_config("default", SMALL), observation_spec,
                          action_spec, 0)
    assert isinstance(agent, Learner) and isinstance(agent, ChaosProbe)
    assert (agent.n_inputs, agent.n_outputs) == (N_IN, N_OUT)
    np.testing.assert_array_equal(agent.action_low, [-1.0, 0.0])
    state = agent.state_dict()
    assert state["W_rec"].shape == (24, 24) and state["W_in"].shape == (24, N_IN)
    assert state["actor.W0"].shape == (16, 24) and state["actor.W1"].shape == (N_OUT, 16)
    assert state["critic1.W0"].shape == (16, N_IN + N_OUT) and state["critic2.W2"].shape == (1, 16)
    actions = run(agent, observations(10))
    assert actions.shape == (10, N_OUT)
    assert np.all((actions >= [-1.0, 0.0]) & (actions <= [1.0, 1.0]))


def test_the_td3_sizes_preset_is_the_default_with_td3s_network_sizes():
    default, td3 = (SPEC.make_config(name, {}) for name in ("default", "td3_sizes"))
    assert (default.actor_hidden, default.critic_hidden, default.batch_size) == (64, 64, 64)
    assert (td3.actor_hidden, td3.critic_hidden, td3.batch_size) == (256, 256, 256)
    sizes = {"actor_hidden": 64, "critic_hidden": 64, "batch_size": 64}
    assert SPEC.make_config("td3_sizes", sizes) == default
    state = SPEC.learner_class(td3, N_IN, N_OUT, 0).state_dict()
    assert state["actor.W0"].shape == (256, td3.n_reservoir)
    assert state["critic1.W1"].shape == (256, 256)


def test_the_reservoir_has_the_spectral_radius_of_its_config():
    for rho in (0.5, 1.5):
        W_rec = make(spectral_radius=rho).state_dict()["W_rec"]
        assert abs(np.max(np.abs(np.linalg.eigvals(W_rec))) - rho) < 1e-9


@pytest.mark.parametrize("changes", [{}, {"leak_rate": 0.3, "actor_hidden": 0},
                                     {"reset_reservoir_each_episode": True}])
def test_acting_is_the_reference_equations_step_for_step(changes):
    """Learn a while (so the readout and critics are not their initial draws), then act on
    beside the numpy reference from the learner's state dict: the same reservoir states,
    actions and TD errors."""
    agent = make(seed=3, **changes)
    obs = observations(80)
    run(agent, obs[:50])
    assert agent.updates > 0
    ref = reference.ReservoirReference(agent.config, agent.state_dict())
    for episode in (obs[50:65], obs[65:]):
        np.testing.assert_allclose(agent.begin_episode(episode[0]), ref.begin_episode(episode[0]),
                                   rtol=1e-12, atol=1e-12)
        for s in episode[1:]:
            action = agent.observe(0.3, s, 1.0, False, learn=False)
            td, expected = ref.observe(0.3, s, 1.0)
            np.testing.assert_allclose(agent.hidden_state(), ref.x, rtol=1e-12, atol=1e-13)
            np.testing.assert_allclose(action, expected, rtol=1e-12, atol=1e-12)
            assert agent.last_td == pytest.approx(td, rel=1e-9, abs=1e-12)


def test_the_reservoir_step_is_the_stated_formula():
    agent = make(leak_rate=0.4)
    s, x = observations(1)[0], np.linspace(-0.5, 0.5, 24)
    d = agent.state_dict()
    expected = 0.6 * x + 0.4 * np.tanh(d["W_rec"] @ x + d["W_in"] @ s + d["b"])
    next_x, action = agent.dynamics_step(s, x)
    np.testing.assert_allclose(next_x, expected, rtol=1e-14)
    m = np.tanh(d["actor.W1"] @ np.maximum(d["actor.W0"] @ next_x + d["actor.b0"], 0) + d["actor.b1"])
    np.testing.assert_allclose(action, m / 2.0, rtol=1e-6)  # default bounds [-0.5, 0.5]
    np.testing.assert_array_equal(agent.action_from_state(next_x), action)


def test_the_jitted_td3_target_and_td_error_are_the_reference_equations():
    """Clipped double-Q with target-policy smoothing (noise beyond noise_clip is clipped) on
    JAX, and the learner's TD error of a transition (numpy), on a learned state."""
    import jax.numpy as jnp

    agent = make(seed=2, noise_clip=0.3)
    run(agent, observations(40))
    d, cfg = agent.state_dict(), agent.config
    batch = agent.buffer.sample(np.random.default_rng(0), 6)
    eps = np.random.default_rng(1).normal(0.0, 0.5, (6, N_OUT))
    assert np.any(np.abs(eps) > cfg.noise_clip)
    device = {k: jnp.asarray(v) for k, v in batch.items()}
    targets = np.asarray(agent._networks.target(agent.nets, device, jnp.asarray(eps, jnp.float32)))
    for i in range(6):
        row = [batch[k][i].astype(np.float64) for k in ("reward", "discount", "next_obs", "next_x")]
        y = reference.td3_target(d, cfg.gamma, cfg.noise_clip, *row, eps[i])
        assert targets[i] == pytest.approx(y, rel=1e-5, abs=1e-6)
        td = agent._td_error({k: v[i].astype(np.float64) for k, v in batch.items()})
        y0 = reference.td3_target(d, cfg.gamma, cfg.noise_clip, *row, np.zeros(N_OUT))
        q1 = reference.q_value(d, "critic1", *(batch[k][i].astype(np.float64) for k in ("obs", "m")))
        assert td == pytest.approx(y0 - q1, rel=1e-9, abs=1e-12)


def test_same_seed_same_run_bit_for_bit_and_another_seed_differs():
    obs = observations(60)
    a, b, c = make(seed=1), make(seed=1), make(seed=2)
    np.testing.assert_array_equal(run(a, obs), run(b, obs))
    assert_same_state(a.state_dict(), b.state_dict())
    assert not np.array_equal(run(c, obs), run(make(seed=1), obs))


def test_a_seed_gives_the_same_run_whatever_numpys_blas_thread_count():
    """OpenBLAS splits a large enough matrix-vector product over its threads, and the split
    changes the last bits; the learner's steps run it on one thread."""
    from chaos_mj.learners.td3_cbrl.learner import numpy_blas

    blas = numpy_blas()
    if max((lib["num_threads"] for lib in blas.info()), default=1) < 2:
        pytest.skip("numpy's BLAS has one thread here (one core), so there is no split")
    states = []
    for threads in (1, 2):
        with blas.limit(limits=threads):
            agent = make(n_reservoir=200)  # W_rec: 40,000 products, over OpenBLAS's threshold
            run(agent, observations(60))
            states.append(agent.state_dict())
    assert_same_state(*states)


def test_a_resumed_learner_continues_exactly_as_an_uninterrupted_one(tmp_path):
    obs = observations(90)
    whole = make(seed=4)
    first = run(whole, obs[:50])
    path = checkpoints.save(tmp_path, whole, None, episode=1, env_steps=50)
    rest = [whole.observe(0.1, s, 1.0, False) for s in obs[50:]]

    resumed = make(seed=99)
    checkpoints.restore(checkpoints.load(path), resumed)
    assert resumed.updates == 49 - SMALL["warmup_steps"] + 1 and len(resumed.buffer) == 49
    np.testing.assert_array_equal(first[-1], resumed.last_action)
    for s, expected in zip(obs[50:], rest):
        np.testing.assert_array_equal(resumed.observe(0.1, s, 1.0, False), expected)
    assert_same_state(whole.state_dict(), resumed.state_dict())


def test_the_state_dict_holds_only_the_filled_buffer_rows_in_float32():
    """One row per state seen in learning; a transition's next state is the row after it."""
    agent = make(buffer_size=30)
    obs = observations(12)
    run(agent, obs)
    d = agent.state_dict()
    assert d["replay.obs"].shape == (12, N_IN) and d["replay.x"].dtype == np.float32
    assert len(agent.buffer) == 11 and d["replay.starts"][:, 0].tolist() == [1.0] * 11 + [0.0]
    np.testing.assert_array_equal(d["replay.obs"], obs.astype(np.float32))
    batch = agent.buffer.sample(np.random.default_rng(0), 50)
    rows = [int(np.flatnonzero((d["replay.obs"] == s).all(axis=1))[0]) for s in batch["obs"]]
    np.testing.assert_array_equal(batch["next_obs"], d["replay.obs"][np.array(rows) + 1])
    run(agent, observations(40, seed=6))  # a new episode: it wraps around
    d = agent.state_dict()
    assert d["replay.x"].shape == (30, 24) and int(d["replay.next"]) == (12 + 40) % 30
    assert len(agent.buffer) == 29  # the first episode's rows are overwritten
    twin = make(buffer_size=30, seed=8)
    twin.load_state_dict(d)
    assert_same_state(d, twin.state_dict())


def test_acting_draws_no_random_numbers():
    """Acting, the pure dynamics and a warm-up before any update touch no generator: the
    learner's own, and numpy's global one."""
    agent = make(seed=5, warmup_steps=1000)
    np.random.seed(7)
    global_state = np.random.get_state()[1].copy()
    before = agent.state_dict()["rng_state"].copy()
    obs = observations(30)
    run(agent, obs, learn=False)
    run(agent, obs, learn=True)  # stored, but no update before warmup_steps
    agent.dynamics_step(obs[0], agent.hidden_state())
    agent.action_from_state(agent.hidden_state())
    np.testing.assert_array_equal(agent.state_dict()["rng_state"], before)
    np.testing.assert_array_equal(np.random.get_state()[1], global_state)
    assert agent.updates == 0
    learning = make(seed=5)
    run(learning, obs)
    assert not np.array_equal(learning.state_dict()["rng_state"], before)  # learning draws


def test_a_bad_state_dict_is_one_user_error_and_changes_nothing():
    agent = make()
    run(agent, observations(30))
    good = agent.state_dict()
    for broken, message in (({k: v for k, v in good.items() if k != "actor.W0"}, "missing key"),
                            ({**good, "W_rec": good["W_rec"][:3]}, "W_rec has shape"),
                            ({**good, "x": good["x"] * np.nan}, "non-finite"),
                            ({**good, "replay.next": np.array(2)}, "does not fit")):
        with pytest.raises(UserError, match=message):
            make(seed=9).load_state_dict(broken)
    other = make(n_reservoir=10)
    with pytest.raises(UserError, match="shape"):
        other.load_state_dict(good)
    assert_same_state(agent.state_dict(), good)


def test_without_jax_the_package_imports_and_the_learner_is_one_line():
    script = ("import sys; sys.modules['jax'] = None\n"
              "from chaos_mj.cli import main\n"
              "from chaos_mj.learners import LEARNERS\n"
              "spec = LEARNERS['td3_cbrl']\n"
              "try:\n"
              "    spec.learner_class(spec.make_config('default', {}), 4, 2, 0)\n"
              "except Exception as exc:\n"
              "    print(type(exc).__name__, exc)\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.stdout.strip() == "UserError td3_cbrl needs the td3 extra: pip install '.[td3]'"


# ----------------------------------------------------------------------------- chaos probe


def test_the_spectral_radius_sets_the_chaos_of_the_reservoir():
    """The probe the analysis uses: the largest exponent of the reservoir under a fixed
    observation is negative at a small spectral radius and positive at a large one."""
    s = np.zeros(N_IN)
    calm = make(n_reservoir=100, spectral_radius=0.5, bias_scale=0.0)
    wild = make(n_reservoir=100, spectral_radius=2.0, bias_scale=0.0)
    assert network_exponent(calm, s, n_steps=300, n_transient=100) < -0.3
    assert network_exponent(wild, s, n_steps=300, n_transient=100) > 0.05
    obs = observations(8)
    one_step = network_one_step_exponent(wild, obs, np.random.default_rng(0), d_before=1e-6)
    assert np.isfinite(one_step)
    assert wild.state_dict()["rng_state"].tolist() == make(
        n_reservoir=100, spectral_radius=2.0, bias_scale=0.0).state_dict()["rng_state"].tolist()


# ----------------------------------------------------------------------------- learning


def test_it_learns_to_reach_a_goal_and_its_td_error_falls():
    """A point on a plane, from the origin to a goal 0.8 away (radius 0.2, at most 0.5 per
    axis a step, so 2 steps at best), rewarded by its progress and 1 at the goal. The
    reservoir's chaos finds the goal at first now and then; TD3 makes it the rule. (Two
    dense inputs here, not reach_avoid's sparse 144: a larger input scale, a smaller rho.)"""
    agent = SPEC.learner_class(SPEC.make_config("default", {
        "n_reservoir": 64, "actor_hidden": 64, "critic_hidden": 64, "batch_size": 64,
        "warmup_steps": 200, "spectral_radius": 1.5, "input_scale": 1.0}), 2, 2, 0)
    goal = np.array([0.8, 0.0])

    def episode(limit=30):
        p = np.zeros(2)
        action, tds = agent.begin_episode(p), []
        for t in range(1, limit + 1):
            before = np.linalg.norm(p - goal)
            p = np.clip(p + action, -1.0, 1.0)
            hit = bool(np.linalg.norm(p - goal) < 0.2)
            action = agent.observe(float(hit) + before - np.linalg.norm(p - goal), p,
                                   0.0 if hit else 1.0, hit or t == limit)
            tds.append(abs(agent.last_td))
            if action is None:
                return t, hit, np.mean(tds)

    results = [episode() for _ in range(120)]
    steps, hits, tds = (np.array(column) for column in zip(*results))
    assert hits[:40].mean() < 0.7 and steps[:40].mean() > 8
    assert hits[-40:].mean() == 1.0 and steps[-40:].mean() <= 2.5
    assert tds[-40:].mean() < 0.5 * tds[20:60].mean()


# ----------------------------------------------------------------------------- commands


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("td3") / "run"
    assert main(["train", "--agent", "td3_cbrl", "--episodes", "4", "--checkpoint-every", "2",
                 "--run-dir", str(run_dir), "--quiet", *TINY_TASK, *TINY_AGENT]) == 0
    return run_dir


def test_train_and_resume_give_the_metrics_of_an_uninterrupted_run(trained, tmp_path):
    config = json.loads((trained / "config.json").read_text())
    assert config["run"]["agent"] == "td3_cbrl" and config["agent_config"]["n_reservoir"] == 32
    short = tmp_path / "short"
    assert main(["train", "--agent", "td3_cbrl", "--episodes", "2", "--run-dir", str(short),
                 "--quiet", *TINY_TASK, *TINY_AGENT]) == 0
    assert main(["train", "--resume", str(short), "--episodes", "4", "--quiet"]) == 0
    assert (short / "metrics.csv").read_bytes() == (trained / "metrics.csv").read_bytes()


def test_sweep_runs_it_locally_and_on_ray_byte_identically(tmp_path):
    """A local grid of two spectral radii gives two runs that differ; one of them, run on
    Ray, gives the same bytes as locally."""
    argv = ["sweep", "--agent", "td3_cbrl", "--seeds", "0", "--episodes", "2", *TINY_AGENT,
            *TINY_TASK, "--workers", "1", "--quiet"]
    assert main([*argv, "--set", "spectral_radius=1.0,2.0", "--out", str(tmp_path / "local")]) == 0
    local = sorted((tmp_path / "local").glob("runs/*/seed0/metrics.csv"))
    assert len(local) == 2 and local[0].read_bytes() != local[1].read_bytes()
    ray = pytest.importorskip("ray")
    started = not ray.is_initialized()  # another module may hold an instance: use it
    if started:
        ray.init(num_cpus=1, include_dashboard=False, logging_level="WARNING")
    try:
        assert main([*argv, "--set", "spectral_radius=2.0", "--backend", "ray",
                     "--out", str(tmp_path / "ray")]) == 0
    finally:
        if started:
            ray.shutdown()
    [remote] = (tmp_path / "ray").glob("runs/*/seed0/metrics.csv")
    same = tmp_path / "local" / remote.relative_to(tmp_path / "ray")  # one configuration's name
    assert same in local and remote.read_bytes() == same.read_bytes()


def test_reproduce_runs_it_with_the_lyapunov_probe(tmp_path):
    out = tmp_path / "repro"
    assert main(["reproduce", "--agent", "td3_cbrl", *TINY_AGENT, "--seeds", "0",
                 "--episodes", "4", "--change-episodes", "2", "--task-option",
                 "time_limit_steps=40", "--frozen-layouts", "1", "--workers", "1",
                 "--out", str(out)]) == 0
    rows = (out / "runs" / "seed0" / "learn" / "lyapunov.csv").read_text().splitlines()
    values = [float(v) for v in rows[1].split(",")[1:4]]  # closed loop, network, Benettin
    assert rows[0].startswith("episode,le_closed_loop") and all(np.isfinite(values[:2]))
    assert "td3_cbrl" in (out / "report.md").read_text()


def test_compare_runs_it_beside_the_chaotic_learner(tmp_path):
    out = tmp_path / "compare"
    assert main(["compare", "--agents", "chaotic,td3_cbrl", "--seeds", "1", "--env-steps", "120",
                 "--workers", "1", "--td3-cbrl-set", "warmup_steps=30", "--td3-cbrl-set",
                 "n_reservoir=32", *TINY_TASK, "--out", str(out)]) == 0
    text = (out / "compare.md").read_text()
    assert "| TD3-CBRL (chaotic reservoir, TD3 readout) |" in text and "| chaotic (ChNN" in text
    assert "--td3-cbrl-set warmup_steps=30" in text


def test_render_shows_a_trained_run_and_leaves_it_alone(trained, tmp_path):
    from chaos_mj.training import load_agent

    before = load_agent(trained).agent.state_dict()
    video = tmp_path / "td3.mp4"
    assert main(["render", str(trained), "--episodes", "1", "--max-steps", "8", "--every", "4",
                 "--size", "160x120", "--hold", "0", "--output", str(video), "-q"]) == 0
    assert video.stat().st_size > 1000
    assert_same_state(load_agent(trained).agent.state_dict(), before)
