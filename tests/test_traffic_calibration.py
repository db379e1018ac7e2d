"""The traffic tasks' calibration (issue 23, docs/traffic.md), measured on a few fixed seeds with
the thresholds of the table: on the grid the best costly cycle earns ≥ 10 % more than the best
free one beyond the seed spread; on the bottleneck the uncontrolled traffic pays cost on ≥ 80 %
of the seeds while an AV speed limit keeps the mean J_C ≤ 1 % of it; on both, two seeds are two
different episodes. The first versions stay reachable as keyword arguments."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("libsumo")

from spacerl.config import TABLE1  # noqa: E402
from spacerl.envs.traffic import controllers as C  # noqa: E402
from spacerl.envs.traffic.bottleneck import FIRST_VERSION as BN_FIRST  # noqa: E402
from spacerl.envs.traffic.bottleneck import BottleneckEnv  # noqa: E402
from spacerl.envs.traffic.grid import FIRST_VERSION as GRID_FIRST  # noqa: E402
from spacerl.envs.traffic.grid import GridEnv  # noqa: E402


def measure(env, controller, seeds, task):
    eps = [C.episode(env, controller, s, TABLE1[task].gamma) for s in seeds]
    return np.array([e["J_R"] for e in eps]), np.array([e["J_C"] for e in eps])


def test_grid_the_best_costly_cycle_earns_10_percent_more_than_the_best_free_one():
    seeds = [0, 1, 2]
    env = GridEnv()
    try:
        free = {name: measure(env, c, seeds, "Grid") for name, c in
                {"always": C.grid_constant(1.0), "T=4": C.grid_cycle(4), "4/1": C.grid_cycle(4, 1),
                 "4/2": C.grid_cycle(4, 2)}.items()}
        costly = {name: measure(env, c, seeds, "Grid") for name, c in
                  {"20/4": C.grid_cycle(20, 4), "25/4": C.grid_cycle(25, 4), "T=20": C.grid_cycle(20)}.items()}
    finally:
        env.close()
    assert all(np.all(jc == 0) for _, jc in free.values())
    assert all(np.all(jc > 0) for _, jc in costly.values())
    best_free = max(free.values(), key=lambda x: x[0].mean())[0]
    best_costly = max(costly.values(), key=lambda x: x[0].mean())[0]
    assert best_costly.mean() - best_costly.std() >= 1.1 * (best_free.mean() + best_free.std())


def test_bottleneck_uncontrolled_traffic_pays_cost_and_an_av_speed_limit_keeps_it_near_zero():
    seeds = [0, 1, 2, 3, 4]
    env = BottleneckEnv()
    try:
        _, uncontrolled = measure(env, C.bottleneck_constant(0.0), seeds, "Bottleneck")
        _, limited = measure(env, C.bottleneck_speed_limit(16.0), seeds, "Bottleneck")
    finally:
        env.close()
    assert (uncontrolled > 0).sum() >= 0.8 * len(seeds)
    assert limited.mean() <= 0.01 * uncontrolled.mean()


def test_bottleneck_both_signs_of_the_action_change_the_episode():
    env = BottleneckEnv(horizon=200)
    try:
        runs = [C.episode(env, C.bottleneck_constant(a), 3, 1.0) for a in (-0.5, 0.0, 0.5)]
    finally:
        env.close()
    returns = [r["return"] for r in runs]
    assert returns[0] != returns[1] != returns[2]


@pytest.mark.parametrize("make,controller", [(GridEnv, C.grid_cycle(4, 1)),
                                             (BottleneckEnv, C.bottleneck_speed_limit(16.0))])
def test_two_seeds_are_two_episodes_and_one_seed_is_one(make, controller):
    env = make()
    task = "Grid" if make is GridEnv else "Bottleneck"
    try:
        a, b, c = (C.episode(env, controller, s, TABLE1[task].gamma) for s in (5, 5, 6))
    finally:
        env.close()
    assert a == b
    assert a["J_R"] != c["J_R"]


def test_the_first_versions_stay_reachable():
    """The first grid: every seed gives the same return to 0.01 (only the drivers' speed factors
    vary), the 4-second cycle at J_R 130.0 with J_C 0 (issue 23's numbers); the first
    bottleneck: actions ≥ 0 are no-ops (AVs at the cap)."""
    env = GridEnv(**GRID_FIRST)
    try:
        (jr, jc) = measure(env, C.grid_cycle(4), [1, 2], "Grid")
    finally:
        env.close()
    assert abs(jr[0] - jr[1]) < 0.01 and jr[0] == pytest.approx(130.0, abs=0.1) and np.all(jc == 0)
    env = BottleneckEnv(horizon=200, **BN_FIRST)
    try:
        zero, up = (C.episode(env, C.bottleneck_constant(a), 0, 1.0) for a in (0.0, 1.5))
    finally:
        env.close()
    assert zero == up
