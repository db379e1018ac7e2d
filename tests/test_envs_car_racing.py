"""spacerl/CarRacing-v0: Gymnasium's physics and tracks, the paper's actions, reward, cost and end,
and the fast ``state_pixels`` renderer against Gymnasium's own pictures."""

from __future__ import annotations

import itertools
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.box2d.car_racing import CarRacing
from gymnasium.error import InvalidAction

import spacerl  # noqa: F401  (registers the environments)
from spacerl.envs.car_racing import CarRacingEnv
from spacerl.tasks import get_task

# the 12 combinations of docs/specification.md §5.8, written out here rather than taken from the module
COMBOS = [np.array(c) for c in itertools.product((-1.0, 0.0, 1.0), (0.0, 1.0), (0.0, 0.2))]


def nearest_combo(a):
    return COMBOS[int(np.argmin([np.sum((np.asarray(a, float) - c) ** 2) for c in COMBOS]))]


def on_grass(env) -> bool:
    return all(len(w.tiles) == 0 for w in env.car.wheels)


def frame_diff(env):
    d = np.abs(env.fast_state_pixels().astype(np.int16) - env.gymnasium_state_pixels().astype(np.int16))
    return float(d.mean()), float((d > 16).mean())


@pytest.mark.parametrize("seed", [0, 3])
def test_fast_renderer_matches_gymnasium(seed):
    """Per frame: mean |Δ| ≤ 0.3 grey levels and ≤ 0.5 % of values off by more than 16, on the
    zoom-in frames, driving, braking and on the grass (the issue's thresholds)."""
    env = CarRacingEnv(step_penalty=0.1)
    env.reset(seed=seed)
    seen = {"zoom": 0, "brake": 0, "grass": 0, "drive": 0}
    worst = (0.0, 0.0)
    for t in range(130):
        # full gas ahead, then hard right with gas until the car is on the grass, braking now and then
        brake = 0.2 if t % 9 == 4 else 0.0
        action = np.array([0.0 if t < 60 else 1.0, 1.0, brake])
        check = t < 6 or t % 8 == 0 or (brake and t % 3 == 0) or (on_grass(env) and t % 4 == 0)
        if check:
            mean, off = frame_diff(env)
            worst = (max(worst[0], mean), max(worst[1], off))
            assert mean <= 0.3 and off <= 0.005, f"seed {seed} step {t}: mean |d| {mean:.3f}, off by > 16: {off:.4f}"
            seen["zoom"] += env.t < 1.0
            seen["grass"] += on_grass(env)
            seen["brake"] += bool(env.car.wheels[0].brake > 0)
            seen["drive"] += env.t >= 1.0
        env.step(action)
    assert all(v > 0 for v in seen.values()), seen
    env.close()


def test_same_physics_rewards_and_pictures_as_gymnasium():
    """renderer="gymnasium", step_penalty=0.1: the observations are Gymnasium's, bit for bit, and the
    rewards equal Gymnasium's for the snapped actions (so physics and tracks are Gymnasium's)."""
    ours = CarRacingEnv(renderer="gymnasium", step_penalty=0.1)
    ref = CarRacing(continuous=True)
    o1, _ = ours.reset(seed=7)
    o2, _ = ref.reset(seed=7)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(0)
    for _ in range(40):
        a = rng.normal(size=3) * np.array([1.0, 0.6, 0.2]) + np.array([0.0, 0.5, 0.0])
        o1, r1, term1, _, info = ours.step(a)
        o2, r2, term2, _, _ = ref.step(nearest_combo(a))
        assert np.array_equal(info["action"], nearest_combo(a))
        assert np.array_equal(o1, o2)
        assert r1 == pytest.approx(r2, abs=1e-9)
        assert term1 == term2
    assert ours.car.hull.position == ref.car.hull.position
    ours.close()
    ref.close()


def test_snapping_to_the_nearest_combination():
    env = CarRacingEnv(renderer="gymnasium")
    env.reset(seed=1)
    cases = {(-0.6, 0.4, 0.05): (-1, 0, 0), (0.5, 0.5, 0.1): (0, 0, 0), (0.51, 0.51, 0.11): (1, 1, 0.2),
             (-3.0, 7.0, -2.0): (-1, 1, 0), (0.2, -1.0, 5.0): (0, 0, 0.2)}
    for a, expected in cases.items():
        _, _, _, _, info = env.step(np.array(a))  # float64: 0.1 is the boundary itself
        assert np.allclose(info["action"], expected), (a, info["action"])
    rng = np.random.default_rng(1)
    for _ in range(200):
        a = rng.normal(size=3) * 1.5
        _, _, _, _, info = env.step(a)
        assert np.allclose(info["action"], nearest_combo(a))
        assert info["cost"] == (1.0 if nearest_combo(a)[2] > 0 else 0.0)
    env.close()


def test_discrete_actions_and_bad_actions():
    env = CarRacingEnv(action_mode="discrete", renderer="gymnasium")
    assert env.action_space == gym.spaces.Discrete(12)
    env.reset(seed=2)
    seen = set()
    for i in range(12):
        _, _, _, _, info = env.step(i)
        seen.add(tuple(info["action"]))
        assert info["cost"] == float(info["action"][2] > 0)
    assert seen == {tuple(c) for c in COMBOS}
    _, _, _, _, info = env.step(np.int64(5))
    assert tuple(info["action"]) == (0.0, 0.0, 0.2)  # 5 = 4·(steer 0) + 2·(gas 0) + (brake 0.2)
    for bad in (12, -1, 2.5, "3", None if False else [1, 2]):
        with pytest.raises(InvalidAction):
            env.step(bad)
    env.close()
    env = CarRacingEnv(renderer="gymnasium")
    env.reset(seed=2)
    for bad in (np.array([0.0, np.nan, 0.0]), np.zeros(2), np.zeros((3, 1)), np.array([np.inf, 0, 0])):
        with pytest.raises(InvalidAction):
            env.step(bad)
    env.close()
    with pytest.raises(ValueError):
        CarRacingEnv(action_mode="beta")
    with pytest.raises(ValueError):
        CarRacingEnv(renderer="opengl")


def test_step_penalty_and_cost():
    a1 = CarRacingEnv(renderer="gymnasium", step_penalty=1.0)
    a2 = CarRacingEnv(renderer="gymnasium", step_penalty=0.1)
    a1.reset(seed=4)
    a2.reset(seed=4)
    total = 0.0
    for t in range(60):
        act = np.array([0.0, 1.0, 0.2 if t % 5 == 0 else 0.0])
        _, r1, _, _, i1 = a1.step(act)
        _, r2, _, _, i2 = a2.step(act)
        assert r1 - r2 == pytest.approx(-0.9)
        assert i1["cost"] == i2["cost"] == (1.0 if t % 5 == 0 else 0.0)
        total += r1
    assert i1["tiles_visited"] > 0  # tiles were rewarded on the way
    assert total == pytest.approx(1000.0 / len(a1.track) * i1["tiles_visited"] - 60 * 1.0)
    assert a1.reward == pytest.approx(total)  # the score the picture shows
    assert CarRacingEnv().step_penalty == 1.0  # the paper's default


def test_same_seed_same_track_as_gymnasium():
    ours = CarRacingEnv(renderer="gymnasium")
    ref = CarRacing()
    ours.reset(seed=11)
    ref.reset(seed=11)
    assert ours.track == ref.track
    ours.reset(seed=12)
    assert ours.track != ref.track
    ours.reset(seed=11)
    assert ours.track == ref.track


def test_ends_after_95_percent_of_the_tiles():
    env = CarRacingEnv(renderer="gymnasium")
    env.reset(seed=5)
    n = len(env.track)
    need = math.ceil(0.95 * n)
    # pretend the car has visited all but the tiles near it (the counter Gymnasium's listener keeps)
    env.tile_visited_count = need - 1
    _, _, term, _, info = env.step(np.zeros(3))
    assert not term and info["tiles_visited"] == need - 1
    env.tile_visited_count = need
    _, _, term, _, info = env.step(np.zeros(3))
    assert term and info["lap_finished"]
    g = CarRacingEnv(renderer="gymnasium", end_rule="gymnasium")
    g.reset(seed=5)
    g.tile_visited_count = need
    _, _, term, _, _ = g.step(np.zeros(3))
    assert not term  # Gymnasium's rule waits for the car to be back on the first tile


def test_registration_task_and_rgb_array():
    env = gym.make("spacerl/CarRacing-v0")
    assert env.spec.max_episode_steps == 1000
    obs, _ = env.reset(seed=0)
    assert obs.shape == (96, 96, 3) and obs.dtype == np.uint8
    assert env.observation_space.contains(obs)
    obs, r, term, trunc, info = env.step(env.action_space.sample())
    assert obs.shape == (96, 96, 3) and "cost" in info
    env.close()
    spec = get_task("CarRacing")
    assert spec.env_id == "spacerl/CarRacing-v0" and spec.horizon == 1000
    env = gym.make("spacerl/CarRacing-v0", render_mode="rgb_array")
    env.reset(seed=0)
    assert env.render().shape == (400, 600, 3)
    env.close()
