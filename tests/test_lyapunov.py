"""Lyapunov estimators on maps whose exponents are known exactly."""

import numpy as np
import pytest

from chaos_mj.analysis.lyapunov import benettin_exponent, one_step_exponent


def scaled_rotation(rho, dim=6, seed=0):
    """A = rho * Q, Q orthogonal: |A d| = rho |d| for every d, so every exponent is ln rho."""
    q, _ = np.linalg.qr(np.random.default_rng(seed).standard_normal((dim, dim)))
    return rho * q


@pytest.mark.parametrize("rho", [0.7, 1.0, 1.3])
def test_linear_scaled_orthogonal_map(rho):
    a = scaled_rotation(rho)
    step = lambda x: a @ x  # noqa: E731
    states = np.random.default_rng(1).standard_normal((10, 6))
    assert one_step_exponent(step, states, np.random.default_rng(2)) == pytest.approx(
        np.log(rho), abs=1e-8
    )
    # x0 = 0: for a linear map only the separation matters, and x stays bounded
    assert benettin_exponent(step, np.zeros(6), 500) == pytest.approx(np.log(rho), abs=1e-8)


def test_one_step_explicit_directions():
    a = scaled_rotation(1.3)
    states = np.ones((3, 6))
    same_for_all = np.arange(6.0) + 1
    per_state = np.eye(6)[:3]
    for directions in (same_for_all, per_state):
        le = one_step_exponent(lambda x: a @ x, states, directions, d_before=1e-4)
        assert le == pytest.approx(np.log(1.3), abs=1e-10)
    with pytest.raises(ValueError):
        one_step_exponent(lambda x: a @ x, states, np.ones((2, 6)))


def test_diagonal_map_largest_exponent():
    a = np.diag([0.5, 1.2, -0.9, 0.1])
    le = benettin_exponent(lambda x: a @ x, np.zeros(4), 2000, renorm_every=3)
    assert le == pytest.approx(np.log(1.2), abs=2e-3)


def logistic(x):
    return 4.0 * x * (1.0 - x)


def test_logistic_map_r4_is_ln2():
    le = benettin_exponent(logistic, np.array([0.3]), 20000, n_transient=100)
    assert le == pytest.approx(np.log(2.0), abs=0.02)


def test_logistic_one_step_is_the_local_stretch():
    """One step from x: ln|F'(x)| = ln|4 (1 - 2x)|, to first order in d."""
    states = np.array([[0.1], [0.3], [0.8], [0.95]])
    le = one_step_exponent(logistic, states, np.ones(1), d_before=1e-9)
    expected = np.mean(np.log(np.abs(4.0 * (1.0 - 2.0 * states[:, 0]))))
    assert le == pytest.approx(expected, abs=1e-6)


def test_superstable_orbit_gives_minus_infinity():
    assert benettin_exponent(lambda x: 0.0 * x, np.ones(2), 10) == -np.inf


def test_benettin_argument_checks():
    with pytest.raises(ValueError):
        benettin_exponent(logistic, np.array([0.3]), 0)
    with pytest.raises(ValueError):
        benettin_exponent(logistic, np.array([0.3]), 10, d0=0.0)
