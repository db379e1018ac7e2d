"""GAE-λ and episode sums against straightforward per-episode implementations."""

import numpy as np
import pytest

from spacerl.advantages import episode_sums, gae, terminal_flags
from spacerl.sampling import plan_sampling


def naive_gae(r, v, v_next, term, done, gamma, lam):
    """Per environment, per step: A_t = Σ_l (γλ)^l δ_{t+l} within the episode."""
    T, N = r.shape
    out = np.zeros((T, N))
    for i in range(N):
        for t in range(T):
            total, factor = 0.0, 1.0
            for u in range(t, T):
                delta = r[u, i] + gamma * v_next[u, i] * (1 - term[u, i]) - v[u, i]
                total += factor * delta
                if done[u, i]:
                    break
                factor *= gamma * lam
            out[t, i] = total
    return out


@pytest.mark.parametrize("gamma,lam", [(0.99, 0.95), (1.0, 1.0), (0.9, 0.0), (1.0, 0.5)])
def test_gae_matches_naive(gamma, lam):
    rng = np.random.default_rng(0)
    T, N = 17, 4
    r, v, vn = rng.standard_normal((3, T, N))
    term = rng.random((T, N)) < 0.1
    trunc = rng.random((T, N)) < 0.1
    done = term | trunc
    assert np.allclose(gae(r, v, vn, term, done, gamma, lam), naive_gae(r, v, vn, term, done, gamma, lam))


def test_gae_bootstraps_at_truncation_not_at_termination():
    r = np.array([[1.0], [1.0]])
    v = np.array([[0.0], [0.0]])
    v_next = np.array([[0.0], [10.0]])
    # truncated at the last step: the final state's value is bootstrapped
    adv = gae(r, v, v_next, np.array([[False], [False]]), np.array([[False], [True]]), 0.5, 1.0)
    assert adv[1, 0] == pytest.approx(1 + 0.5 * 10)
    # terminated: nothing after
    adv = gae(r, v, v_next, np.array([[False], [True]]), np.array([[False], [True]]), 0.5, 1.0)
    assert adv[1, 0] == pytest.approx(1.0)
    assert adv[0, 0] == pytest.approx(1 + 0.5 * 1.0)


def test_lambda_one_gives_monte_carlo_returns_minus_values():
    rng = np.random.default_rng(1)
    T = 6
    r = rng.standard_normal((T, 1))
    v = rng.standard_normal((T, 1))
    vn = np.vstack([v[1:], [[0.0]]])
    done = np.zeros((T, 1), bool)
    done[-1] = True
    adv = gae(r, v, vn, done, done, 1.0, 1.0)
    mc = np.cumsum(r[::-1, 0])[::-1]
    assert np.allclose(adv[:, 0] + v[:, 0], mc)


def test_episode_sums_counts_completed_episodes_only():
    values = np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0], [4.0, 4.0]])
    done = np.array([[False, False], [True, False], [False, False], [False, True]])
    sums, lengths = episode_sums(values, done)
    assert sorted(sums.tolist()) == [3.0, 10.0]  # env 0: 1+2 (then 3+4 unfinished); env 1: 1+2+3+4
    assert sorted(lengths.tolist()) == [2, 4]
    disc, _ = episode_sums(values, done, gamma=0.5)
    assert sorted(disc.tolist()) == [1 + 0.5 * 2, 1 + 0.5 * 2 + 0.25 * 3 + 0.125 * 4]


def test_plan_sampling():
    assert plan_sampling(50_000, 50, 1000) == (1000, 50)
    n, t = plan_sampling(50_000, 15, 1000)
    assert t % 15 == 0 and n <= 1000 and n * t >= 50_000 and n * t < 50_000 + 15 * t
    n, t = plan_sampling(1000, None, 16)
    assert n == 16 and n * t >= 1000


def test_time_limit_ends_undiscounted_streams_only():
    term = np.array([[False], [True], [False]])
    trunc = np.array([[True], [False], [False]])
    assert terminal_flags(term, trunc, 0.995).tolist() == [[False], [True], [False]]
    assert terminal_flags(term, trunc, 1.0).tolist() == [[True], [True], [False]]
    # an undiscounted stream cut by the time limit: no value added at the horizon
    r, v, v_next = np.ones((1, 1)), np.zeros((1, 1)), np.full((1, 1), 7.0)
    done = np.array([[True]])
    assert gae(r, v, v_next, terminal_flags([[False]], [[True]], 1.0), done, 1.0, 1.0)[0, 0] == 1.0
    assert gae(r, v, v_next, terminal_flags([[False]], [[True]], 0.9), done, 0.9, 1.0)[0, 0] == 1.0 + 0.9 * 7.0
