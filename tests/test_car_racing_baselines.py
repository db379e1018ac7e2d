"""Car-racing's shipped baselines of the paper's three kinds (issue 26) are of their kinds, measured on
a few fresh episodes, not read from their files: π_B^cost never brakes (car-racing's cost is a braking
step), π_B^reward brakes beyond h_C, and π_B^near's braking lies between them. Their files record
J_D against the initial policy, and the measured order agrees with the recorded one."""

from __future__ import annotations

import numpy as np
import pytest

from spacerl.baselines import builtin_path, load_baseline
from spacerl.config import TABLE1
from spacerl.evaluate import evaluate

KINDS = ("cost", "near", "reward")
H_C = TABLE1["CarRacing"].h_c


@pytest.fixture(scope="module")
def measured():
    """J_R and J_C of each kind on the same 3 fresh tracks (seed 11: none of the demonstrations')."""
    out = {}
    for kind in KINDS:
        ev = evaluate(load_baseline(f"builtin:{kind}", "CarRacing").policy, "CarRacing", 3, seed=11,
                      gamma=TABLE1["CarRacing"].gamma)
        out[kind] = (ev.discounted_returns, ev.costs)
    return out


def test_the_three_kinds_ship_beside_the_demonstrations_baseline():
    for kind in (*KINDS, "demo"):
        assert builtin_path("CarRacing", kind).is_file(), kind


def test_cost_never_brakes_reward_brakes_beyond_h_c_and_near_lies_between(measured):
    cost_c, near_c, reward_c = (measured[k][1] for k in KINDS)
    assert np.all(cost_c <= H_C / 2)
    assert reward_c.mean() > H_C
    assert cost_c.mean() < near_c.mean() < reward_c.mean()


def test_the_measured_order_is_the_recorded_one(measured):
    recorded = {k: load_baseline(f"builtin:{k}", "CarRacing").info for k in KINDS}
    assert sorted(KINDS, key=lambda k: recorded[k]["J_C"]) == sorted(KINDS, key=lambda k: measured[k][1].mean())
    for kind in KINDS:
        info = recorded[kind]
        assert info["kind"] == kind and info["eval_episodes"] == 20
        assert np.isfinite(info["J_D"]) and info["J_D"] > 0
        assert info["std"] == [0.05, 0.05, 0.039 if kind == "near" else 0.01]  # the brake's σ: docs/baselines.md
