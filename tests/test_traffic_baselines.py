"""The shipped traffic baselines on the new settings (issue 23) are of their kinds, measured on a
few fresh episodes, not read from their files: on the grid π_B^cost pays nothing, π_B^reward pays
and earns more, π_B^near pays a little; on the bottleneck π_B^cost pays nothing and earns less
than π_B^reward. Their files record J_D against the initial policy."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("libsumo")

from spacerl.baselines import load_baseline  # noqa: E402
from spacerl.config import TABLE1  # noqa: E402
from spacerl.evaluate import evaluate  # noqa: E402


def measured(task: str, kind: str, episodes: int):
    policy = load_baseline(f"builtin:{kind}", task).policy
    ev = evaluate(policy, task, episodes, seed=11, gamma=TABLE1[task].gamma)
    return ev.discounted_returns, ev.costs


def test_grid_baselines_are_of_their_kinds():
    cost_r, cost_c = measured("Grid", "cost", 3)
    reward_r, reward_c = measured("Grid", "reward", 3)
    assert np.all(cost_c == 0)
    assert np.all(reward_c > 100) and reward_r.min() > 1.1 * cost_r.max()
    near_r, near_c = measured("Grid", "near", 3)
    assert 0 < near_c.mean() < 0.1 * reward_c.mean()


def test_bottleneck_baselines_are_of_their_kinds():
    cost_r, cost_c = measured("Bottleneck", "cost", 3)
    reward_r, reward_c = measured("Bottleneck", "reward", 3)
    assert np.all(cost_c == 0)
    assert reward_r.mean() > cost_r.mean()


@pytest.mark.parametrize("task", ["Grid", "Bottleneck"])
def test_traffic_baselines_record_their_divergence_from_the_initial_policy(task):
    for kind in ("cost", "reward", "near"):
        info = load_baseline(f"builtin:{kind}", task).info
        assert np.isfinite(info["J_D"]) and info["J_D"] > 0
